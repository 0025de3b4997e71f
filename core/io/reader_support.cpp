#include "io/reader_support.h"

#include "field/curvilinear_grid.h"
#include "field/rectilinear_grid.h"
#include "util/errors.h"

#include <sys/resource.h>
#include <unistd.h>

#include <algorithm>
#include <bit>
#include <charconv>
#include <climits>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>

namespace flowscene::io {

void check_options(const std::string& path, const FieldOptions& options, const std::vector<std::string>& allowed,
                   const std::string& format) {
  for (const auto& [key, value] : options) {
    if (std::find(allowed.begin(), allowed.end(), key) != allowed.end()) continue;
    std::string known;
    for (const auto& a : allowed) known += (known.empty() ? "" : ", ") + a;
    throw UsageError(path + ": unknown option '" + key + "' for " + format + " files (" +
                     (known.empty() ? "they take no options" : "known: " + known) + ")");
  }
}

double physical_memory_bytes() {
  const long pages = sysconf(_SC_PHYS_PAGES), page = sysconf(_SC_PAGESIZE);
  if (pages <= 0 || page <= 0) return 16e9;  // unknown: a modest workstation
  return double(pages) * double(page);
}

namespace {
std::string gigabytes(double bytes) {
  char text[32];
  std::snprintf(text, sizeof text, "%.3g GB", bytes / 1e9);
  return text;
}
}  // namespace

double allocatable_bytes() {
  double most = physical_memory_bytes();
  rlimit limit{};
  for (int resource : {RLIMIT_AS, RLIMIT_DATA}) {
    if (getrlimit(resource, &limit) != 0 || limit.rlim_cur == RLIM_INFINITY) continue;
    double used = 0;  // the virtual size, in pages (/proc/self/statm)
    std::ifstream("/proc/self/statm") >> used;
    most = std::min(most, double(limit.rlim_cur) - used * double(sysconf(_SC_PAGESIZE)));
  }
  return std::max(most, 0.0);
}

std::string memory_shortfall(double bytes) {
  const double limit = allocatable_bytes();
  if (bytes <= limit) return "";
  return gigabytes(bytes) + ", more than the " + gigabytes(limit) + " of memory this process may allocate";
}

void check_memory(const std::string& path, const std::string& place, double bytes, const std::string& what) {
  if (const std::string shortfall = memory_shortfall(bytes); !shortfall.empty())
    throw InputError(path, place, what + " needs " + shortfall + " (corrupt header?)");
}

std::string read_file_bytes(const std::string& path) {
  std::error_code ec;
  if (std::filesystem::is_directory(path, ec)) throw InputError(path, "", "is a folder, not a file");
  const auto size = std::filesystem::file_size(path, ec);
  if (ec) throw InputError(path, "", "cannot read: " + ec.message());
  check_memory(path, "", double(size), "reading the file");
  std::ifstream in(path, std::ios::binary);
  if (!in) throw InputError(path, "", "cannot open");
  std::string bytes(size, '\0');
  in.read(bytes.data(), std::streamsize(size));
  if (std::size_t(in.gcount()) != size) throw InputError(path, "", "cannot read (file changed while reading?)");
  return bytes;
}

GridDims checked_dims(const std::string& path, const std::string& place, std::int64_t nx, std::int64_t ny,
                      std::int64_t nz, std::size_t value_bytes) {
  const std::int64_t n[3] = {nx, ny, nz};
  for (int a = 0; a < 3; ++a) {
    if (n[a] < 1)
      throw InputError(path, place, std::string("dimension ") + "xyz"[a] + " is " + std::to_string(n[a]) +
                                        "; every axis needs at least 1 node");
    if (n[a] > INT_MAX)
      throw InputError(path, place, std::string("dimension ") + "xyz"[a] + " is " + std::to_string(n[a]) +
                                        ", beyond the 2^31-1 nodes an axis may have");
  }
  const std::string shape = std::to_string(nx) + "x" + std::to_string(ny) + "x" + std::to_string(nz);
  // Twice: the decoded values and the Field they are copied into.
  check_memory(path, place, 2.0 * double(nx) * double(ny) * double(nz) * 3.0 * double(value_bytes),
               "a " + shape + " grid of vectors");
  return {int(nx), int(ny), int(nz)};
}

std::string line_place(std::size_t line) { return "line " + std::to_string(line); }
std::string byte_place(std::size_t offset) { return "byte " + std::to_string(offset); }

std::string quote_token(std::string_view token) {
  std::string out = "'";
  for (std::size_t i = 0; i < token.size() && i < 24; ++i) {
    const unsigned char c = static_cast<unsigned char>(token[i]);
    out += (c >= 32 && c < 127) ? char(c) : '?';
  }
  return out + (token.size() > 24 ? "...'" : "'");
}

namespace {
// from_chars takes no leading '+'; a token like "+-1" stays invalid.
bool strip_plus(std::string_view& token) {
  if (!token.empty() && token[0] == '+') {
    token.remove_prefix(1);
    if (!token.empty() && (token[0] == '+' || token[0] == '-')) return false;
  }
  return !token.empty();
}
}  // namespace

bool token_to_double(std::string_view token, double& out) {
  if (!strip_plus(token)) return false;
  const char* end = token.data() + token.size();
  auto [ptr, ec] = std::from_chars(token.data(), end, out);
  if (ptr != end) return false;
  if (ec == std::errc::result_out_of_range) {
    out = std::strtod(std::string(token).c_str(), nullptr);  // +-HUGE_VAL or a denormal/zero
    return true;
  }
  return ec == std::errc();
}

bool token_to_float(std::string_view token, float& out) {
  if (!strip_plus(token)) return false;
  const char* end = token.data() + token.size();
  auto [ptr, ec] = std::from_chars(token.data(), end, out);
  if (ptr != end) return false;
  if (ec == std::errc::result_out_of_range) {
    double d = 0;
    if (!token_to_double(token, d)) return false;
    out = float(d);
    return true;
  }
  return ec == std::errc();
}

bool token_to_int(std::string_view token, std::int64_t& out) {
  if (!strip_plus(token)) return false;
  const char* end = token.data() + token.size();
  auto [ptr, ec] = std::from_chars(token.data(), end, out);
  return ec == std::errc() && ptr == end;
}

std::size_t scalar_size(ScalarType type) {
  switch (type) {
    case ScalarType::i8:
    case ScalarType::u8: return 1;
    case ScalarType::i16:
    case ScalarType::u16: return 2;
    case ScalarType::i32:
    case ScalarType::u32:
    case ScalarType::f32: return 4;
    case ScalarType::i64:
    case ScalarType::u64:
    case ScalarType::f64: return 8;
  }
  return 1;
}

namespace {
constexpr bool host_big_endian = std::endian::native == std::endian::big;

template <typename T>
T load_ordered(const char* p, bool big_endian) {
  unsigned char b[sizeof(T)];
  std::memcpy(b, p, sizeof(T));
  if (big_endian != host_big_endian) std::reverse(b, b + sizeof(T));
  T value;
  std::memcpy(&value, b, sizeof(T));
  return value;
}

template <typename T>
void swap_each(T* values, std::size_t count) {
  for (std::size_t i = 0; i < count; ++i) {
    unsigned char b[sizeof(T)];
    std::memcpy(b, values + i, sizeof(T));
    std::reverse(b, b + sizeof(T));
    std::memcpy(values + i, b, sizeof(T));
  }
}
}  // namespace

double load_scalar(const char* p, ScalarType type, bool big_endian) {
  switch (type) {
    case ScalarType::i8: return double(load_ordered<std::int8_t>(p, big_endian));
    case ScalarType::u8: return double(load_ordered<std::uint8_t>(p, big_endian));
    case ScalarType::i16: return double(load_ordered<std::int16_t>(p, big_endian));
    case ScalarType::u16: return double(load_ordered<std::uint16_t>(p, big_endian));
    case ScalarType::i32: return double(load_ordered<std::int32_t>(p, big_endian));
    case ScalarType::u32: return double(load_ordered<std::uint32_t>(p, big_endian));
    case ScalarType::i64: return double(load_ordered<std::int64_t>(p, big_endian));
    case ScalarType::u64: return double(load_ordered<std::uint64_t>(p, big_endian));
    case ScalarType::f32: return double(load_ordered<float>(p, big_endian));
    case ScalarType::f64: return load_ordered<double>(p, big_endian);
  }
  return 0;
}

void to_host_byte_order(VectorValues& v, bool big_endian) {
  if (big_endian == host_big_endian) return;
  if (v.is_double) swap_each(v.d.data(), v.d.size());
  else swap_each(v.f.data(), v.f.size());
}

void load_vectors(const char* bytes, std::size_t count, ScalarType type, bool big_endian, VectorValues& out) {
  out.is_double = type == ScalarType::f64;
  if (out.is_double) {
    out.f.clear();
    out.d.resize(count);
    std::memcpy(out.d.data(), bytes, count * sizeof(double));
  } else {
    out.d.clear();
    out.f.resize(count);
    std::memcpy(out.f.data(), bytes, count * sizeof(float));
  }
  to_host_byte_order(out, big_endian);
}

void check_coordinates(const std::string& path, const std::string& place, char axis, const std::vector<double>& coords) {
  for (std::size_t i = 0; i < coords.size(); ++i) {
    if (!std::isfinite(coords[i]))
      throw InputError(path, place, std::string(1, axis) + " coordinate " + std::to_string(i) + " is not finite");
    if (i > 0 && !(coords[i] > coords[i - 1])) {
      char text[160];
      std::snprintf(text, sizeof text, "%c coordinates must increase strictly: [%zu] = %.9g follows %.9g", axis, i,
                    coords[i], coords[i - 1]);
      throw InputError(path, place, text);
    }
  }
}

void check_uniform_geometry(const std::string& path, const std::string& place, GridGeometry& geometry) {
  const int n[3] = {geometry.dims.nx, geometry.dims.ny, geometry.dims.nz};
  double origin[3] = {geometry.origin.x, geometry.origin.y, geometry.origin.z};
  double spacing[3] = {geometry.spacing.x, geometry.spacing.y, geometry.spacing.z};
  for (int a = 0; a < 3; ++a) {
    if (!std::isfinite(origin[a]))
      throw InputError(path, place, std::string("origin ") + "xyz"[a] + " is not finite");
    if (n[a] == 1 && !(std::isfinite(spacing[a]) && spacing[a] > 0)) spacing[a] = 1;  // never used
    if (!(std::isfinite(spacing[a]) && spacing[a] > 0))
      throw InputError(path, place, std::string("spacing ") + "xyz"[a] + " must be positive and finite, got " +
                                        std::to_string(spacing[a]));
  }
  geometry.spacing = {spacing[0], spacing[1], spacing[2]};
}

namespace {
template <typename Real>
std::unique_ptr<Field> make_rectilinear(std::vector<double> coords[3], std::vector<Real>&& values) {
  auto grid = std::make_unique<RectilinearGridT<Real>>(coords[0], coords[1], coords[2]);
  grid->data() = std::move(values);
  return grid;
}
}  // namespace

std::unique_ptr<Field> make_grid_field(const GridGeometry& geometry, VectorValues&& values) {
  const GridDims d = geometry.dims;
  if (geometry.uniform && !values.is_double) {
    auto grid = std::make_unique<UniformGrid>(d, geometry.origin, geometry.spacing);
    const float* v = values.f.data();
    for (int k = 0; k < d.nz; ++k)
      for (int j = 0; j < d.ny; ++j)
        for (int i = 0; i < d.nx; ++i, v += 3) grid->set_node(i, j, k, {v[0], v[1], v[2]});
    values.f = {};
    return grid;
  }
  std::vector<double> coords[3];
  if (geometry.uniform) {
    const int n[3] = {d.nx, d.ny, d.nz};
    for (int a = 0; a < 3; ++a) {
      coords[a].resize(std::size_t(n[a]));
      for (int i = 0; i < n[a]; ++i) coords[a][std::size_t(i)] = geometry.origin[a] + i * geometry.spacing[a];
    }
  } else {
    for (int a = 0; a < 3; ++a) coords[a] = geometry.coords[a];
  }
  if (values.is_double) return make_rectilinear<double>(coords, std::move(values.d));
  return make_rectilinear<float>(coords, std::move(values.f));
}

std::unique_ptr<Field> make_curvilinear_field(const std::string& path, const std::string& place, GridDims dims,
                                              std::vector<double>&& xyz, VectorValues&& values) {
  if (dims.nx < 2 || dims.ny < 2 || dims.nz < 2)
    throw InputError(path, place,
                     "a structured grid of " + std::to_string(dims.nx) + " x " + std::to_string(dims.ny) + " x " +
                         std::to_string(dims.nz) + " nodes has no volume cells (every axis needs 2 or more nodes)");
  for (std::size_t n = 0; n < xyz.size(); ++n)
    if (!std::isfinite(xyz[n]))
      throw InputError(path, place, "node " + std::to_string(n / 3) + " has a non-finite coordinate");
  CurvilinearBlock block;
  block.dims = dims;
  block.xyz = std::move(xyz);
  if (values.is_double) {
    block.vectors.resize(values.d.size());
    for (std::size_t n = 0; n < values.d.size(); ++n) block.vectors[n] = float(values.d[n]);
  } else {
    block.vectors = std::move(values.f);
  }
  std::vector<CurvilinearBlock> blocks;
  blocks.push_back(std::move(block));
  try {
    return std::make_unique<CurvilinearGrid>(std::move(blocks));
  } catch (const UsageError& e) {  // the grid's own checks: a fault of the file here
    throw InputError(path, place, e.what());
  }
}

}  // namespace flowscene::io

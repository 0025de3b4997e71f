// PLOT3D grid and solution (Q) files, as plot3d.h describes them.
//
// One walker serves every variant: for a candidate format it steps through the
// header (block count, dimensions), the record markers and the value sections,
// checking each against the file, and decodes only once the candidate is known to
// fit. read_plot3d() tries the candidates in order of preference and keeps the
// first that fits the file exactly (no bytes missing, none left over):
//
//   binary: Fortran record markers before none (valid markers rarely occur by
//           chance); the byte order in which the first 4-byte integer is the more
//           plausible (small, positive) first; 3D before 2D; single precision
//           before double; no IBLANK before IBLANK; single block before multi.
//   ASCII:  3D before 2D; no IBLANK before IBLANK; single block before multi. The
//           text has no precision, so a file is taken as double precision when a
//           number has more than the 9 significant digits a float needs, else as
//           single (values rounded to float, as a binary single file holds them).
//
// A Q file takes byte order, markers, block layout and 2D/3D from its grid and
// detects its own precision (and ASCII-ness). When no candidate fits, the error
// is the one of the candidate that got furthest (see Failure).
#include "io/plot3d.h"

#include "io/reader_support.h"
#include "util/errors.h"
#include "util/write_file.h"

#include <algorithm>
#include <bit>
#include <climits>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <limits>
#include <string_view>
#include <utility>

namespace flowscene::io {

namespace {

constexpr const char* dim_names[3] = {"ni", "nj", "nk"};

// The sniffer reads this much of a file: the headers of up to ~87,000 blocks.
constexpr std::size_t sniff_bytes = std::size_t(1) << 20;

bool is_space(char c) { return c == ' ' || c == '\t' || c == '\n' || c == '\r' || c == '\v' || c == '\f'; }

// Printable text in the first 256 bytes; binary headers hold zero bytes.
bool looks_ascii(std::string_view bytes) {
  const std::size_t n = std::min<std::size_t>(bytes.size(), 256);
  for (std::size_t i = 0; i < n; ++i) {
    const unsigned char c = static_cast<unsigned char>(bytes[i]);
    if (!((c >= 32 && c < 127) || is_space(bytes[i]))) return false;
  }
  return true;
}

// More significant digits than a float needs (9) mean the text holds doubles.
bool long_number(std::string_view token) {
  std::size_t digits = 0;
  bool leading = true;
  for (char c : token) {
    if (c == 'e' || c == 'E' || c == 'd' || c == 'D') break;
    if (c < '0' || c > '9') continue;
    if (c != '0') leading = false;
    if (!leading) ++digits;
  }
  return digits > 9;
}

bool any_long_number(const std::vector<std::string_view>& tokens) {
  return std::any_of(tokens.begin(), tokens.end(), long_number);
}

// A real token; Fortran's D exponent (1.5D+00) reads as E.
bool parse_real(std::string_view token, double& out) {
  if (token.find_first_of("dD") == std::string_view::npos) return token_to_double(token, out);
  std::string t(token);
  for (char& c : t)
    if (c == 'd' || c == 'D') c = 'e';
  return token_to_double(t, out);
}

// v as a single-precision file holds it; beyond float's range, +-inf.
float to_float(double v) {
  constexpr double largest = double(std::numeric_limits<float>::max());
  if (std::isfinite(v) && std::fabs(v) > largest)
    return v > 0 ? std::numeric_limits<float>::infinity() : -std::numeric_limits<float>::infinity();
  return float(v);
}

std::string count_of(std::uint64_t n, const std::string& unit) {
  return std::to_string(n) + " " + unit + (n == 1 ? "" : "s");
}

std::string describe(const Plot3DFormat& f, bool grid) {
  std::string d = f.ascii ? "ASCII, " : "";
  d += f.three_d ? "3D" : "2D";
  d += f.double_precision ? ", double precision" : ", single precision";
  if (!f.ascii) {
    d += f.big_endian ? ", big-endian" : ", little-endian";
    d += f.records ? ", Fortran record markers" : ", no record markers";
  }
  d += f.multi_block ? ", multi-block" : ", single block";
  if (grid) d += f.iblank ? ", IBLANK" : ", no IBLANK";
  return d;
}

struct Dims {
  int n[3] = {1, 1, 1};
  std::size_t count() const { return std::size_t(n[0]) * std::size_t(n[1]) * std::size_t(n[2]); }
};

// A file's bytes and, for ASCII, its tokens. When sniffing, bytes is only the
// file's beginning: nothing is decoded and markers beyond it are not checked.
// Not copyable: tokens point into bytes.
struct Source {
  Source(std::string file, std::string data, std::size_t file_size, bool is_ascii, bool sniff)
      : path(std::move(file)), bytes(std::move(data)), size(file_size), ascii(is_ascii), sniffing(sniff) {
    if (!ascii) return;
    std::size_t n = 0;
    for (std::size_t i = 0; i < bytes.size(); ++i)
      if (!is_space(bytes[i]) && (i == 0 || is_space(bytes[i - 1]))) ++n;
    check_memory(path, "", double(n) * double(sizeof(std::string_view)),
                 "the index of the file's " + std::to_string(n) + " numbers");
    tokens.reserve(n);
    for (std::size_t i = 0; i < bytes.size();) {
      while (i < bytes.size() && is_space(bytes[i])) ++i;
      const std::size_t start = i;
      while (i < bytes.size() && !is_space(bytes[i])) ++i;
      if (i > start) tokens.emplace_back(bytes.data() + start, i - start);
    }
    // The last token may be cut where the bytes read end.
    if (sniffing && size > bytes.size() && !bytes.empty() && !is_space(bytes.back()) && !tokens.empty())
      tokens.pop_back();
    token_count = tokens.size();
  }
  Source(const Source&) = delete;
  Source& operator=(const Source&) = delete;

  std::string path, bytes;
  std::size_t size = 0;  // of the whole file
  bool ascii = false, sniffing = false;
  std::vector<std::string_view> tokens;
  std::size_t token_count = 0;  // in the whole file (more than tokens.size() when sniffing)
};

// Why a candidate format does not fit, and how far it got. A candidate that read
// its whole header ranks above one that did not, a longer header above a shorter
// one (more of the file agrees with it: a truncated 3D file is not taken for a 2D
// one with trailing bytes), then the later problem above the earlier.
struct Failure {
  bool header_done = false;
  std::size_t header_end = 0;
  std::size_t at = 0;  // byte offset; token index in ASCII files
  std::string problem;
};

bool ranks_above(const Failure& a, const Failure& b) {
  if (a.header_done != b.header_done) return a.header_done;
  if (a.header_done && a.header_end != b.header_end) return a.header_end > b.header_end;
  return a.at > b.at;
}

// The best failure so far; ties keep the earlier (preferred) candidate.
struct BestFailure {
  std::optional<Failure> failure;
  Plot3DFormat format;
  void offer(const Failure& f, const Plot3DFormat& candidate) {
    if (failure && !ranks_above(f, *failure)) return;
    failure = f;
    format = candidate;
  }
};

InputError to_error(const Source& s, const Failure& f, const Plot3DFormat& format, bool grid) {
  const std::string place = s.ascii ? "value " + std::to_string(f.at + 1) : byte_place(f.at);
  return InputError(s.path, place, f.problem + " (" + describe(format, grid) + ")");
}

// Steps through a file in one candidate format. Positions are bytes, or tokens in
// ASCII files; every step checks that the file holds what it takes.
class Walker {
 public:
  Walker(const Source& source, const Plot3DFormat& format)
      : s_(source), f_(format), value_size_(format.double_precision ? 8 : 4),
        end_(source.ascii ? source.token_count : source.size) {}

  const Plot3DFormat& format() const { return f_; }
  const std::string& path() const { return s_.path; }
  std::size_t value_size() const { return value_size_; }
  std::size_t pos() const { return pos_; }
  void header_done() {
    header_done_ = true;
    header_end_ = pos_;
  }

  [[noreturn]] void fail(std::size_t at, std::string problem) const {
    throw Failure{header_done_, header_end_, at, std::move(problem)};
  }

  // An int32 (binary) or a whole-number token (ASCII).
  std::int64_t take_int(const std::string& what) {
    const std::size_t at = pos_;
    if (s_.ascii) {
      if (pos_ >= end_) fail(at, "file ends after " + count_of(end_, "value") + ", where " + what + " should be");
      if (pos_ >= s_.tokens.size()) fail(at, "beyond the part of the file read");  // sniffing
      std::int64_t v = 0;
      if (!token_to_int(s_.tokens[pos_], v))
        fail(at, what + ": expected a whole number, found " + quote_token(s_.tokens[pos_]));
      ++pos_;
      return v;
    }
    if (end_ - pos_ < 4) fail(at, "file ends at byte " + std::to_string(end_) + ", where " + what + " should be");
    if (pos_ + 4 > s_.bytes.size()) fail(at, "beyond the part of the file read");  // sniffing
    const auto v = std::int64_t(load_scalar(s_.bytes.data() + pos_, ScalarType::i32, f_.big_endian));
    pos_ += 4;
    return v;
  }

  // The 4-byte length before or after a record (binary files with markers only).
  void marker(std::size_t record_bytes, const std::string& what, bool after) {
    if (s_.ascii || !f_.records) return;
    const std::size_t at = pos_;
    const std::string which = std::string("the record marker ") + (after ? "after " : "before ") + what;
    if (end_ - pos_ < 4) fail(at, "file ends at byte " + std::to_string(end_) + ", where " + which + " should be");
    pos_ += 4;
    if (at + 4 > s_.bytes.size()) return;  // sniffing: not read
    const auto v = std::int64_t(load_scalar(s_.bytes.data() + at, ScalarType::i32, f_.big_endian));
    if (v != std::int64_t(record_bytes))
      fail(at, which + " says " + std::to_string(v) + " bytes, expected " + std::to_string(record_bytes));
  }

  // Fails unless the file holds count more values of size bytes (tokens in ASCII).
  void need(std::size_t count, std::size_t size, const std::string& what) const {
    const std::size_t unit = s_.ascii ? 1 : size;
    const std::size_t left = end_ - pos_;
    if (count <= left / unit) return;
    const std::uint64_t missing = std::uint64_t(count) * std::uint64_t(unit) - std::uint64_t(left);
    if (s_.ascii)
      fail(pos_, "file ends after " + count_of(end_, "value") + " but " + what + " need " + std::to_string(missing) +
                     " more");
    fail(pos_, "file ends at byte " + std::to_string(end_) + " but " + what + " need " + count_of(missing, "byte") +
                   " more");
  }

  // per_array reals for each of n_arrays arrays, one array after the other,
  // decoded into arrays[a] when arrays is given. ASCII tokens are checked either way.
  void take_reals(std::size_t per_array, std::size_t n_arrays, std::vector<double>* const* arrays,
                  const std::string& what) {
    const std::size_t count = per_array * n_arrays;
    need(count, value_size_, what);
    const std::size_t start = pos_;
    pos_ += s_.ascii ? count : count * value_size_;
    if (s_.ascii) {
      for (std::size_t a = 0; a < n_arrays; ++a) {
        if (arrays) arrays[a]->resize(per_array);
        for (std::size_t i = 0; i < per_array; ++i) {
          const std::size_t t = start + a * per_array + i;
          if (t >= s_.tokens.size()) return;  // sniffing: the rest was not read
          double v = 0;
          if (!parse_real(s_.tokens[t], v))
            fail(t, "expected a number in " + what + ", found " + quote_token(s_.tokens[t]));
          if (arrays) (*arrays[a])[i] = f_.double_precision ? v : double(to_float(v));
        }
      }
      return;
    }
    if (!arrays || s_.sniffing) return;
    const ScalarType type = f_.double_precision ? ScalarType::f64 : ScalarType::f32;
    for (std::size_t a = 0; a < n_arrays; ++a) {
      std::vector<double>& out = *arrays[a];
      out.resize(per_array);
      const char* p = s_.bytes.data() + start + a * per_array * value_size_;
      for (std::size_t i = 0; i < per_array; ++i) out[i] = load_scalar(p + i * value_size_, type, f_.big_endian);
    }
  }

  // count int32 values (IBLANK), into out when given.
  void take_ints(std::size_t count, std::vector<int>* out, const std::string& what) {
    need(count, 4, what);
    const std::size_t start = pos_;
    pos_ += s_.ascii ? count : count * 4;
    if (out) out->resize(count);
    if (s_.ascii) {
      for (std::size_t i = 0; i < count; ++i) {
        const std::size_t t = start + i;
        if (t >= s_.tokens.size()) return;  // sniffing
        std::int64_t v = 0;
        if (!token_to_int(s_.tokens[t], v) || v < INT32_MIN || v > INT32_MAX)
          fail(t, "expected a 32-bit whole number in " + what + ", found " + quote_token(s_.tokens[t]));
        if (out) (*out)[i] = int(v);
      }
      return;
    }
    if (!out || s_.sniffing) return;
    for (std::size_t i = 0; i < count; ++i)
      (*out)[i] = int(load_scalar(s_.bytes.data() + start + 4 * i, ScalarType::i32, f_.big_endian));
  }

  // The file must end where the last block does.
  void finish() const {
    if (pos_ == end_) return;
    if (s_.ascii)
      fail(pos_, count_of(end_ - pos_, "value") + " follow the last block (the file should end after value " +
                     std::to_string(pos_) + ")");
    fail(pos_, count_of(end_ - pos_, "byte") + " follow the last block (the file should end at byte " +
                   std::to_string(pos_) + ")");
  }

 private:
  const Source& s_;
  const Plot3DFormat f_;
  const std::size_t value_size_;
  const std::size_t end_;
  std::size_t pos_ = 0;
  bool header_done_ = false;
  std::size_t header_end_ = 0;
};

// The block count (multi-block files) and every block's dimensions; with expect (a
// Q file) they must be the grid's. bytes_per_node: what decoding a node allocates,
// for the memory guard, checked before anything of that size exists.
std::vector<Dims> walk_header(Walker& w, const std::vector<Dims>* expect, double bytes_per_node) {
  const Plot3DFormat& f = w.format();
  const std::size_t ndims = f.three_d ? 3 : 2;
  std::int64_t nblocks = 1;
  if (f.multi_block) {
    w.marker(4, "the block count", false);
    const std::size_t at = w.pos();
    nblocks = w.take_int("the block count");
    if (nblocks < 1)
      w.fail(at, "the block count is " + std::to_string(nblocks) + "; a multi-block file holds at least 1 block");
    if (expect && std::size_t(nblocks) != expect->size())
      w.fail(at, "the Q file has " + count_of(std::uint64_t(nblocks), "block") + " but the grid has " +
                     count_of(expect->size(), "block"));
    w.marker(4, "the block count", true);
  }
  const std::size_t nb = std::size_t(nblocks);
  const std::string what = nb == 1 ? "the dimensions" : "the dimensions of " + std::to_string(nb) + " blocks";
  w.marker(4 * ndims * nb, what, false);
  w.need(ndims * nb, 4, what);  // before anything of nb's size is allocated
  std::vector<Dims> dims;
  double nodes = 0;
  for (std::size_t b = 0; b < nb; ++b) {
    const std::size_t first = w.pos();
    const std::string name = "block " + std::to_string(b + 1) + "'s ";
    Dims d;
    for (std::size_t a = 0; a < ndims; ++a) {
      const std::size_t at = w.pos();
      const std::int64_t v = w.take_int(name + dim_names[a]);
      if (v < 1 || v > INT_MAX)
        w.fail(at, name + dim_names[a] + " is " + std::to_string(v) + "; every dimension must be in [1, 2^31)");
      d.n[a] = int(v);
      if (expect && d.n[a] != (*expect)[b].n[a])
        w.fail(at, name + dim_names[a] + " is " + std::to_string(v) + " in the Q file but " +
                       std::to_string((*expect)[b].n[a]) + " in the grid");
    }
    nodes += double(d.n[0]) * double(d.n[1]) * double(d.n[2]);
    const std::string shape = std::to_string(d.n[0]) + "x" + std::to_string(d.n[1]) + "x" + std::to_string(d.n[2]);
    try {
      check_memory(w.path(), "", nodes * bytes_per_node,
                   b == 0 ? "a " + shape + " block" : "blocks 1 to " + std::to_string(b + 1) + " (the last " + shape + ")");
    } catch (const InputError& e) {
      std::string problem = e.what();
      const std::string prefix = w.path() + ": ";
      if (problem.compare(0, prefix.size(), prefix) == 0) problem.erase(0, prefix.size());
      w.fail(first, problem);
    }
    dims.push_back(d);
  }
  w.marker(4 * ndims * nb, what, true);
  w.header_done();
  return dims;
}

// A grid file: the header, then per block the coordinates and the IBLANK values;
// decoded into out when given. Throws Failure.
std::vector<Dims> walk_grid(const Source& s, const Plot3DFormat& f, std::vector<Plot3DBlock>* out) {
  Walker w(s, f);
  const std::size_t ndims = f.three_d ? 3 : 2;
  const std::vector<Dims> dims = walk_header(w, nullptr, 3.0 * 8 + (f.iblank ? 4 : 0));
  if (out) out->assign(dims.size(), Plot3DBlock{});
  for (std::size_t b = 0; b < dims.size(); ++b) {
    const std::size_t count = dims[b].count();
    const std::string name = "block " + std::to_string(b + 1) + "'s ";
    const std::size_t record = count * (ndims * w.value_size() + (f.iblank ? 4 : 0));
    const std::string what = name + (f.iblank ? "coordinates and IBLANK values" : "coordinates");
    Plot3DBlock* block = out ? &(*out)[b] : nullptr;
    std::vector<double>* arrays[3] = {nullptr, nullptr, nullptr};
    if (block) {
      block->ni = dims[b].n[0];
      block->nj = dims[b].n[1];
      block->nk = dims[b].n[2];
      arrays[0] = &block->x;
      arrays[1] = &block->y;
      arrays[2] = &block->z;
    }
    w.marker(record, what, false);
    w.take_reals(count, ndims, block ? arrays : nullptr, name + "coordinates");
    if (f.iblank) w.take_ints(count, block ? &block->iblank : nullptr, name + "IBLANK values");
    w.marker(record, what, true);
    if (block && !f.three_d) block->z.assign(count, 0.0);
  }
  w.finish();
  return dims;
}

// A Q file for a grid of the given dims; decoded into out (the grid's blocks) when
// given. Throws Failure.
void walk_q(const Source& s, const Plot3DFormat& f, const std::vector<Dims>& grid, std::vector<Plot3DBlock>* out) {
  Walker w(s, f);
  const std::vector<Dims> dims = walk_header(w, &grid, 5.0 * 8);
  const std::size_t nvars = f.three_d ? 5 : 4;
  for (std::size_t b = 0; b < dims.size(); ++b) {
    const std::size_t count = dims[b].count();
    const std::string name = "block " + std::to_string(b + 1) + "'s ";
    Plot3DBlock* block = out ? &(*out)[b] : nullptr;

    const std::size_t free_stream_bytes = 4 * w.value_size();
    std::vector<double> free_stream;
    std::vector<double>* free_stream_array[1] = {&free_stream};
    w.marker(free_stream_bytes, name + "free-stream values", false);
    w.take_reals(4, 1, block ? free_stream_array : nullptr, name + "Mach number, angle of attack, Reynolds number and time");
    w.marker(free_stream_bytes, name + "free-stream values", true);

    // 2D files hold density, two momenta and energy: energy stays in q[4].
    std::vector<double>* arrays[5] = {nullptr, nullptr, nullptr, nullptr, nullptr};
    if (block) {
      for (std::size_t v = 0; v < nvars; ++v) arrays[v] = &block->q[v];
      if (!f.three_d) arrays[3] = &block->q[4];
    }
    const std::size_t record = nvars * count * w.value_size();
    w.marker(record, name + "solution", false);
    w.take_reals(count, nvars, block ? arrays : nullptr, name + "solution values");
    w.marker(record, name + "solution", true);
    if (block) {
      if (!f.three_d) block->q[3].assign(count, 0.0);
      block->has_q = true;
      block->mach = free_stream[0];
      block->alpha = free_stream[1];
      block->reynolds = free_stream[2];
      block->time = free_stream[3];
    }
  }
  w.finish();
}

// The values an unset override may take, the preferred one first.
std::vector<bool> choices(const std::optional<bool>& fixed, bool preferred) {
  if (fixed) return {*fixed};
  return {preferred, !preferred};
}

// The first 4-byte integer is a record marker, a block count or a dimension: small
// and positive. The byte order in which it is that goes first.
bool big_endian_first(std::string_view bytes) {
  if (bytes.size() < 4) return false;
  const double little = load_scalar(bytes.data(), ScalarType::i32, false);
  const double big = load_scalar(bytes.data(), ScalarType::i32, true);
  return big >= 1 && (little < 1 || big < little);
}

std::vector<Plot3DFormat> grid_candidates(const Source& s, const Plot3DOverrides& o) {
  std::vector<Plot3DFormat> out;
  Plot3DFormat f;
  f.ascii = s.ascii;
  if (s.ascii) {
    f.big_endian = false;
    f.records = false;
    f.double_precision = o.double_precision ? *o.double_precision : any_long_number(s.tokens);
    for (bool three_d : choices(o.three_d, true))
      for (bool iblank : choices(o.iblank, false))
        for (bool multi : choices(o.multi_block, false)) {
          f.three_d = three_d;
          f.iblank = iblank;
          f.multi_block = multi;
          out.push_back(f);
        }
    return out;
  }
  for (bool records : choices(o.records, true))
    for (bool big : choices(o.big_endian, big_endian_first(s.bytes)))
      for (bool three_d : choices(o.three_d, true))
        for (bool dbl : choices(o.double_precision, false))
          for (bool iblank : choices(o.iblank, false))
            for (bool multi : choices(o.multi_block, false)) {
              f.records = records;
              f.big_endian = big;
              f.three_d = three_d;
              f.double_precision = dbl;
              f.iblank = iblank;
              f.multi_block = multi;
              out.push_back(f);
            }
  return out;
}

// A Q file shares its grid's block layout and 2D/3D, and (both binary) its byte
// order and markers; its precision is its own.
std::vector<Plot3DFormat> q_candidates(const Source& q, const Plot3DFormat& grid, const Plot3DOverrides& o) {
  std::vector<Plot3DFormat> out;
  Plot3DFormat f = grid;
  f.iblank = false;
  f.ascii = q.ascii;
  if (q.ascii) {
    f.big_endian = false;
    f.records = false;
    f.double_precision = o.double_precision ? *o.double_precision : any_long_number(q.tokens);
    out.push_back(f);
    return out;
  }
  // A binary Q file beside an ASCII grid has its own byte order and markers.
  const std::vector<bool> records = grid.ascii ? choices(o.records, true) : std::vector<bool>{grid.records};
  const std::vector<bool> big =
      grid.ascii ? choices(o.big_endian, big_endian_first(q.bytes)) : std::vector<bool>{grid.big_endian};
  for (bool r : records)
    for (bool be : big)
      for (bool dbl : choices(o.double_precision, false)) {
        f.records = r;
        f.big_endian = be;
        f.double_precision = dbl;
        out.push_back(f);
      }
  return out;
}

// format= wins; records=fortran means binary; else the bytes decide.
bool treat_as_ascii(std::string_view bytes, const Plot3DOverrides& o) {
  if (o.ascii) return *o.ascii;
  if (o.records.value_or(false)) return false;
  return looks_ascii(bytes);
}

std::string read_nonempty(const std::string& path) {
  std::string bytes = read_file_bytes(path);
  if (bytes.empty()) throw InputError(path, "", "the file is empty (not a PLOT3D file)");
  return bytes;
}

// Tokens in the whole file, read in pieces (the sniffer holds only the beginning).
std::size_t count_file_tokens(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  std::vector<char> buffer(std::size_t(1) << 20);
  std::size_t n = 0;
  bool in_token = false;
  while (in) {
    in.read(buffer.data(), std::streamsize(buffer.size()));
    const auto got = std::size_t(in.gcount());
    if (got == 0) break;
    for (std::size_t i = 0; i < got; ++i) {
      const bool space = is_space(buffer[i]);
      if (!space && !in_token) ++n;
      in_token = !space;
    }
  }
  return n;
}

// ---- writing ------------------------------------------------------------------

// One file in memory, in one format.
class Writer {
 public:
  Writer(const Plot3DFormat& format, const std::string& path) : f_(format), path_(path) {}

  void marker(std::size_t record_bytes) {
    if (f_.ascii || !f_.records) return;
    if (record_bytes > std::size_t(INT32_MAX))
      throw UsageError(path_ + ": a record of " + std::to_string(record_bytes) +
                       " bytes does not fit a 4-byte Fortran record marker (write records=none)");
    put(std::int32_t(record_bytes));
  }
  void integer(int v) {
    if (f_.ascii) item(std::to_string(v));
    else put(std::int32_t(v));
  }
  // Enough digits to read back the same float or double.
  void real(double v) {
    if (!f_.ascii) {
      if (f_.double_precision) put(v);
      else put(to_float(v));
      return;
    }
    char text[40];
    if (f_.double_precision) std::snprintf(text, sizeof text, "%.17g", v);
    else std::snprintf(text, sizeof text, "%.9g", double(to_float(v)));
    item(text);
  }
  // ASCII: what follows starts a new line.
  void line() {
    if (!f_.ascii || on_line_ == 0) return;
    out_ += '\n';
    on_line_ = 0;
  }
  std::string take() {
    line();
    return std::move(out_);
  }

 private:
  template <typename T>
  void put(T v) {
    char b[sizeof(T)];
    std::memcpy(b, &v, sizeof(T));
    if (f_.big_endian != (std::endian::native == std::endian::big)) std::reverse(b, b + sizeof(T));
    out_.append(b, sizeof(T));
  }
  void item(std::string_view text) {
    if (on_line_ == 6) line();
    if (on_line_ > 0) out_ += ' ';
    out_ += text;
    ++on_line_;
  }

  Plot3DFormat f_;
  std::string path_;
  std::string out_;
  int on_line_ = 0;
};

void write_header(Writer& w, const std::vector<Plot3DBlock>& blocks, const Plot3DFormat& f) {
  const std::size_t ndims = f.three_d ? 3 : 2;
  if (f.multi_block) {
    w.marker(4);
    w.integer(int(blocks.size()));
    w.marker(4);
    w.line();
  }
  w.marker(4 * ndims * blocks.size());
  for (const Plot3DBlock& b : blocks) {
    w.integer(b.ni);
    w.integer(b.nj);
    if (f.three_d) w.integer(b.nk);
    w.line();
  }
  w.marker(4 * ndims * blocks.size());
}

void check_size(const std::string& path, std::size_t block, const std::string& array, std::size_t size,
                std::size_t count) {
  if (size != count)
    throw UsageError(path + ": block " + std::to_string(block + 1) + "'s " + array + " has " + std::to_string(size) +
                     " values, expected ni*nj*nk = " + std::to_string(count));
}

}  // namespace

Plot3DOverrides parse_plot3d_options(const std::map<std::string, std::string>& options) {
  Plot3DOverrides o;
  const auto pick = [](const std::string& key, const std::string& value, const char* yes, const char* no,
                       std::optional<bool>& target) {
    if (value == yes) target = true;
    else if (value == no) target = false;
    else
      throw UsageError("PLOT3D option " + key + "=" + value + ": expected " + key + "=" + yes + " or " + key + "=" +
                       no);
  };
  for (const auto& [key, value] : options) {
    if (key == "q") continue;  // the solution's path: the caller's
    if (key == "format") pick(key, value, "ascii", "binary", o.ascii);
    else if (key == "endian") pick(key, value, "big", "little", o.big_endian);
    else if (key == "records") pick(key, value, "fortran", "none", o.records);
    else if (key == "blocks") pick(key, value, "multi", "single", o.multi_block);
    else if (key == "dims") pick(key, value, "3", "2", o.three_d);
    else if (key == "precision") pick(key, value, "double", "single", o.double_precision);
    else if (key == "iblank") pick(key, value, "yes", "no", o.iblank);
    else
      throw UsageError("unknown PLOT3D option '" + key +
                       "' (known: q, format, endian, records, blocks, dims, precision, iblank)");
  }
  return o;
}

Plot3DData read_plot3d(const std::string& grid_path, const std::string& q_path, const Plot3DOverrides& overrides) {
  if (overrides.ascii.value_or(false) && overrides.records.value_or(false))
    throw UsageError(grid_path + ": records=fortran describes binary PLOT3D files, not format=ascii");

  std::string grid_bytes = read_nonempty(grid_path);
  const bool grid_ascii = treat_as_ascii(grid_bytes, overrides);
  const std::size_t grid_size = grid_bytes.size();
  const Source grid(grid_path, std::move(grid_bytes), grid_size, grid_ascii, false);
  std::optional<Source> q;
  if (!q_path.empty()) {
    std::string q_bytes = read_nonempty(q_path);
    const bool q_ascii = treat_as_ascii(q_bytes, overrides);
    const std::size_t q_size = q_bytes.size();
    q.emplace(q_path, std::move(q_bytes), q_size, q_ascii, false);
  }

  // Walk without decoding until a grid format (and a Q format for it) fits.
  BestFailure grid_failure, q_failure;
  bool grid_fitted = false;
  for (const Plot3DFormat& gf : grid_candidates(grid, overrides)) {
    std::vector<Dims> dims;
    try {
      dims = walk_grid(grid, gf, nullptr);
    } catch (const Failure& f) {
      grid_failure.offer(f, gf);
      continue;
    }
    std::optional<Plot3DFormat> fitting_q;
    if (q) {
      for (const Plot3DFormat& qf : q_candidates(*q, gf, overrides)) {
        try {
          walk_q(*q, qf, dims, nullptr);
          fitting_q = qf;
          break;
        } catch (const Failure& f) {
          if (!grid_fitted) q_failure.offer(f, qf);  // reported for the first grid format that fits
        }
      }
      grid_fitted = true;
      if (!fitting_q) continue;  // another grid format may suit the Q file
    }

    Plot3DData data;
    data.grid_format = gf;
    try {
      walk_grid(grid, gf, &data.blocks);
    } catch (const Failure& f) {
      throw to_error(grid, f, gf, true);  // not reached: the same walk fitted
    }
    if (q) {
      try {
        walk_q(*q, *fitting_q, dims, &data.blocks);
      } catch (const Failure& f) {
        throw to_error(*q, f, *fitting_q, false);
      }
      data.q_format = *fitting_q;
    }
    return data;
  }
  if (q_failure.failure) throw to_error(*q, *q_failure.failure, q_failure.format, false);
  throw to_error(grid, *grid_failure.failure, grid_failure.format, true);
}

void write_plot3d(const Plot3DData& data, const std::string& grid_path, const std::string& q_path,
                  const Plot3DFormat& format) {
  const std::vector<Plot3DBlock>& blocks = data.blocks;
  if (blocks.empty()) throw UsageError(grid_path + ": no blocks to write");
  if (!format.multi_block && blocks.size() > 1)
    throw UsageError(grid_path + ": a single-block PLOT3D file cannot hold " + std::to_string(blocks.size()) +
                     " blocks (write blocks=multi)");
  if (blocks.size() > std::size_t(INT32_MAX)) throw UsageError(grid_path + ": too many blocks for PLOT3D");
  const std::size_t ndims = format.three_d ? 3 : 2;
  std::size_t with_q = 0;
  for (std::size_t b = 0; b < blocks.size(); ++b) {
    const Plot3DBlock& k = blocks[b];
    if (k.ni < 1 || k.nj < 1 || k.nk < 1)
      throw UsageError(grid_path + ": block " + std::to_string(b + 1) + " is " + std::to_string(k.ni) + "x" +
                       std::to_string(k.nj) + "x" + std::to_string(k.nk) + "; every dimension must be at least 1");
    if (!format.three_d && k.nk != 1)
      throw UsageError(grid_path + ": block " + std::to_string(b + 1) + " is 3D (nk = " + std::to_string(k.nk) +
                       "); a 2D PLOT3D file holds only blocks with nk = 1");
    const std::size_t count = k.count();
    check_size(grid_path, b, "x", k.x.size(), count);
    check_size(grid_path, b, "y", k.y.size(), count);
    if (format.three_d) check_size(grid_path, b, "z", k.z.size(), count);
    if (format.iblank && !k.iblank.empty()) check_size(grid_path, b, "IBLANK", k.iblank.size(), count);
    if (k.has_q) ++with_q;
  }
  const bool write_q = !q_path.empty() && with_q > 0;
  if (write_q) {
    for (std::size_t b = 0; b < blocks.size(); ++b) {
      const Plot3DBlock& k = blocks[b];
      if (!k.has_q)
        throw UsageError(q_path + ": block " + std::to_string(b + 1) +
                         " has no solution; a Q file needs one for every block");
      for (std::size_t v = 0; v < 5; ++v)
        if (v != 3 || format.three_d) check_size(q_path, b, "q[" + std::to_string(v) + "]", k.q[v].size(), k.count());
    }
  }

  const std::size_t value_size = format.double_precision ? 8 : 4;
  Writer g(format, grid_path);
  write_header(g, blocks, format);
  for (const Plot3DBlock& k : blocks) {
    const std::size_t count = k.count();
    const std::size_t record = count * (ndims * value_size + (format.iblank ? 4 : 0));
    const std::vector<double>* coords[3] = {&k.x, &k.y, &k.z};
    g.marker(record);
    for (std::size_t a = 0; a < ndims; ++a) {
      g.line();
      for (double v : *coords[a]) g.real(v);
    }
    if (format.iblank) {
      g.line();
      for (std::size_t i = 0; i < count; ++i) g.integer(k.iblank.empty() ? 1 : k.iblank[i]);  // none: all field points
    }
    g.marker(record);
  }
  const std::string grid_bytes = g.take();

  std::string q_bytes;
  if (write_q) {
    Writer w(format, q_path);
    write_header(w, blocks, format);
    // 2D files hold density, two momenta and energy (q[4]).
    const std::size_t vars_3d[5] = {0, 1, 2, 3, 4}, vars_2d[4] = {0, 1, 2, 4};
    const std::size_t nvars = format.three_d ? 5 : 4;
    for (const Plot3DBlock& k : blocks) {
      w.line();
      w.marker(4 * value_size);
      for (double v : {k.mach, k.alpha, k.reynolds, k.time}) w.real(v);
      w.marker(4 * value_size);
      const std::size_t record = nvars * k.count() * value_size;
      w.marker(record);
      for (std::size_t v = 0; v < nvars; ++v) {
        w.line();
        for (double value : k.q[format.three_d ? vars_3d[v] : vars_2d[v]]) w.real(value);
      }
      w.marker(record);
    }
    q_bytes = w.take();
  }
  // Both files built before either is written.
  write_file_atomic(grid_path, grid_bytes);
  if (write_q) write_file_atomic(q_path, q_bytes);
}

bool looks_like_plot3d_grid(const std::string& path) {
  try {
    std::error_code ec;
    if (!std::filesystem::is_regular_file(path, ec)) return false;
    const std::uintmax_t size = std::filesystem::file_size(path, ec);
    if (ec || size == 0) return false;
    std::ifstream in(path, std::ios::binary);
    if (!in) return false;
    std::string head(std::size_t(std::min<std::uintmax_t>(size, sniff_bytes)), '\0');
    in.read(head.data(), std::streamsize(head.size()));
    head.resize(std::size_t(in.gcount()));
    const bool ascii = looks_ascii(head);
    Source s(path, std::move(head), std::size_t(size), ascii, true);
    if (ascii) {
      std::int64_t first = 0;
      if (s.tokens.empty() || !token_to_int(s.tokens[0], first) || first < 1) return false;  // not a header
      if (s.size > s.bytes.size()) s.token_count = count_file_tokens(path);
    }
    for (const Plot3DFormat& f : grid_candidates(s, Plot3DOverrides{})) {
      try {
        walk_grid(s, f, nullptr);
        return true;
      } catch (const Failure&) {
      }
    }
  } catch (const std::exception&) {
  }
  return false;
}

}  // namespace flowscene::io

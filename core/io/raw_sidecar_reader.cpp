// Raw vectors with a JSON sidecar: FILE.raw holds nx*ny*nz vectors, xyz interleaved,
// x fastest, no header; FILE.raw.json (or FILE.json) says how to read it:
//
//   {"dims": [nx, ny, nz], "origin": [x, y, z], "spacing": [sx, sy, sz],
//    "dtype": "float32" | "float64", "byte_order": "little" | "big", "components": 3}
//
// A rectilinear grid gives "x", "y", "z" coordinate arrays instead of origin and
// spacing. dims and dtype are required; origin defaults to 0, spacing to 1,
// byte_order to little. Unknown keys are errors, so a misspelt key is not ignored.
#include "io/field_readers.h"

#include "util/errors.h"

#include <nlohmann/json.hpp>

#include <cmath>
#include <filesystem>
#include <fstream>

namespace flowscene::io {

namespace {

std::string find_sidecar(const std::string& path) {
  std::error_code ec;
  const std::string beside = path + ".json";
  if (std::filesystem::exists(beside, ec)) return beside;
  const std::string replaced = std::filesystem::path(path).replace_extension(".json").string();
  if (std::filesystem::exists(replaced, ec)) return replaced;
  throw InputError(path, "", "no sidecar: looked for " + beside + " and " + replaced +
                                 " (dims, origin, spacing, dtype, byte_order)");
}

// Reads the sidecar's keys, naming the key in every error.
class Sidecar {
 public:
  explicit Sidecar(std::string path) : path_(std::move(path)) {
    const std::string text = read_file_bytes(path_);
    try {
      json_ = nlohmann::json::parse(text);
    } catch (const nlohmann::json::parse_error& e) {
      // e.what() repeats the position in its own words; keep the reason only.
      std::string what = e.what();
      if (auto c = what.rfind(": "); c != std::string::npos) what = what.substr(c + 2);
      throw InputError(path_, byte_place(e.byte), "not valid JSON: " + what);
    }
    if (!json_.is_object()) throw InputError(path_, "", "the sidecar must be a JSON object");
    for (const auto& [key, value] : json_.items())
      if (key != "dims" && key != "origin" && key != "spacing" && key != "x" && key != "y" && key != "z" &&
          key != "dtype" && key != "byte_order" && key != "components" && key != "comment")
        fail(key, "unknown key (known: dims, origin, spacing, x, y, z, dtype, byte_order, components, comment)");
  }

  [[noreturn]] void fail(const std::string& key, const std::string& problem) const {
    throw InputError(path_, "key '" + key + "'", problem);
  }
  bool has(const char* key) const { return json_.contains(key); }

  std::vector<double> numbers(const char* key, std::size_t count, bool need_count) const {
    const auto& v = json_.at(key);
    if (!v.is_array()) fail(key, "must be an array of numbers");
    if (need_count && v.size() != count)
      fail(key, "must hold " + std::to_string(count) + " numbers, holds " + std::to_string(v.size()));
    std::vector<double> out;
    out.reserve(v.size());
    for (std::size_t i = 0; i < v.size(); ++i) {
      if (!v[i].is_number()) fail(key, "element " + std::to_string(i) + " is not a number");
      const double d = v[i].get<double>();
      if (!std::isfinite(d)) fail(key, "element " + std::to_string(i) + " is not finite");
      out.push_back(d);
    }
    return out;
  }

  std::int64_t whole(const char* key, std::size_t index) const {
    const auto& e = json_.at(key)[index];
    if (!e.is_number_integer()) fail(key, "element " + std::to_string(index) + " is not a whole number");
    return e.get<std::int64_t>();
  }

  std::string text(const char* key, const std::string& fallback) const {
    if (!has(key)) return fallback;
    if (!json_.at(key).is_string()) fail(key, "must be a string");
    return json_.at(key).get<std::string>();
  }

  const nlohmann::json& at(const char* key) const { return json_.at(key); }
  const std::string& path() const { return path_; }

 private:
  std::string path_;
  nlohmann::json json_;
};

}  // namespace

FieldFileContents read_raw_sidecar(const std::string& path, const FieldOptions& options) {
  check_options(path, options, {}, "raw");
  std::error_code ec;
  if (!std::filesystem::exists(path, ec)) throw InputError(path, "", "no such file");
  const Sidecar meta(find_sidecar(path));

  if (!meta.has("dims")) meta.fail("dims", "missing: [nx, ny, nz] node counts");
  if (!meta.at("dims").is_array() || meta.at("dims").size() != 3) meta.fail("dims", "must be [nx, ny, nz]");
  GridGeometry geometry;
  geometry.dims = checked_dims(meta.path(), "key 'dims'", meta.whole("dims", 0), meta.whole("dims", 1),
                               meta.whole("dims", 2), sizeof(float));

  if (!meta.has("dtype")) meta.fail("dtype", "missing: \"float32\" or \"float64\"");
  const std::string dtype = meta.text("dtype", "");
  if (dtype != "float32" && dtype != "float64") meta.fail("dtype", quote_token(dtype) + ": must be float32 or float64");
  const std::string order = meta.text("byte_order", "little");
  if (order != "little" && order != "big") meta.fail("byte_order", quote_token(order) + ": must be little or big");
  if (meta.has("components") && !(meta.at("components").is_number_integer() && meta.at("components") == 3))
    meta.fail("components", "must be 3 (xyz interleaved)");

  const bool rectilinear = meta.has("x") || meta.has("y") || meta.has("z");
  if (rectilinear) {
    if (meta.has("origin") || meta.has("spacing"))
      meta.fail(meta.has("origin") ? "origin" : "spacing", "give either origin and spacing or x, y, z coordinates");
    const int n[3] = {geometry.dims.nx, geometry.dims.ny, geometry.dims.nz};
    const char* keys[3] = {"x", "y", "z"};
    for (int a = 0; a < 3; ++a) {
      if (!meta.has(keys[a])) meta.fail(keys[a], "missing (x, y and z come together)");
      geometry.coords[a] = meta.numbers(keys[a], std::size_t(n[a]), true);
      check_coordinates(meta.path(), std::string("key '") + keys[a] + "'", keys[a][0], geometry.coords[a]);
    }
    geometry.uniform = false;
  } else {
    if (meta.has("origin")) {
      auto o = meta.numbers("origin", 3, true);
      geometry.origin = {o[0], o[1], o[2]};
    }
    if (meta.has("spacing")) {
      auto s = meta.numbers("spacing", 3, true);
      geometry.spacing = {s[0], s[1], s[2]};
    }
    check_uniform_geometry(meta.path(), "key 'spacing'", geometry);
  }

  const ScalarType type = dtype == "float64" ? ScalarType::f64 : ScalarType::f32;
  const std::size_t values = 3 * geometry.dims.count();
  const std::uintmax_t expected = std::uintmax_t(values) * scalar_size(type);
  const std::uintmax_t size = std::filesystem::file_size(path, ec);
  if (ec) throw InputError(path, "", "cannot read: " + ec.message());
  if (size < expected)
    throw InputError(path, byte_place(size),
                     "file ends after " + std::to_string(size) + " bytes; dims " + std::to_string(geometry.dims.nx) +
                         "x" + std::to_string(geometry.dims.ny) + "x" + std::to_string(geometry.dims.nz) + " of " +
                         dtype + " vectors need " + std::to_string(expected) + " (truncated?)");
  if (size > expected)
    throw InputError(path, byte_place(expected),
                     std::to_string(size - expected) + " bytes more than dims and dtype account for (" +
                         std::to_string(expected) + ")");
  if (type == ScalarType::f64) check_memory(path, "", 2.0 * double(expected), "the float64 vectors");

  // Read straight into the value array: raw files can be large.
  VectorValues v;
  v.is_double = type == ScalarType::f64;
  char* data = nullptr;
  if (v.is_double) v.d.resize(values), data = reinterpret_cast<char*>(v.d.data());
  else v.f.resize(values), data = reinterpret_cast<char*>(v.f.data());
  std::ifstream in(path, std::ios::binary);
  in.read(data, std::streamsize(expected));
  if (!in) throw InputError(path, "", "cannot read");
  to_host_byte_order(v, order == "big");

  FieldFileContents out;
  out.field = make_grid_field(geometry, std::move(v));
  out.format = "raw " + dtype + " " + order + "-endian, xyz interleaved, sidecar " + meta.path();
  out.arrays = {"vectors: " + dtype + ", 3 components (read)"};
  return out;
}

}  // namespace flowscene::io

// Legacy VTK files (.vtk), as specified in "VTK File Formats" (VTK User's Guide,
// Kitware, ch. 19, "Simple Legacy Formats"), versions 1.0 to 5.1:
//
//   # vtk DataFile Version 3.0        header line
//   any title                         up to 256 characters
//   ASCII | BINARY                    BINARY data is big-endian and follows the
//   DATASET STRUCTURED_POINTS         newline that ends its keyword line
//   DIMENSIONS nx ny nz
//   ORIGIN x y z
//   SPACING sx sy sz                  (ASPECT_RATIO before VTK 2.0)
//   POINT_DATA n
//   SCALARS name type [ncomp] / LOOKUP_TABLE name / values ...
//   VECTORS name float|double / 3n values
//
// RECTILINEAR_GRID replaces ORIGIN/SPACING with X_COORDINATES nx type / values
// (likewise Y, Z); STRUCTURED_GRID with POINTS n type / 3n values, one position per
// node, i fastest (a curvilinear grid). Every attribute is walked over by its count, so SCALARS,
// LOOKUP_TABLE, COLOR_SCALARS, NORMALS, TEXTURE_COORDINATES, TENSORS, FIELD arrays,
// CELL_DATA and 5.x METADATA blocks (ASCII lines up to a blank line) are skipped
// correctly in either encoding. Keywords are case-insensitive, as VTK reads them.
#include "io/field_readers.h"

#include "util/errors.h"

#include <algorithm>
#include <cctype>
#include <cmath>
#include <optional>

namespace flowscene::io {

namespace {

bool is_space(char c) { return c == ' ' || c == '\t' || c == '\n' || c == '\r' || c == '\v' || c == '\f'; }

std::string upper(std::string_view s) {
  std::string out(s);
  for (char& c : out) c = char(std::toupper(static_cast<unsigned char>(c)));
  return out;
}

// VTK 4.2+ writes spaces and other specials in array names as %XX.
std::string decode_percent_escapes(std::string_view name) {
  std::string out;
  for (std::size_t i = 0; i < name.size(); ++i) {
    if (name[i] == '%' && i + 2 < name.size() && std::isxdigit(static_cast<unsigned char>(name[i + 1])) &&
        std::isxdigit(static_cast<unsigned char>(name[i + 2]))) {
      out += char(std::stoi(std::string(name.substr(i + 1, 2)), nullptr, 16));
      i += 2;
    } else {
      out += name[i];
    }
  }
  return out;
}

// A data type as legacy VTK names it.
struct LegacyType {
  std::string name;
  ScalarType scalar = ScalarType::f32;
  bool bit = false;     // packed bits in binary files
  bool string = false;  // not readable here
};

std::optional<LegacyType> parse_type(std::string_view token) {
  const std::string t = [&] {
    std::string s(token);
    for (char& c : s) c = char(std::tolower(static_cast<unsigned char>(c)));
    return s;
  }();
  LegacyType type{t};
  if (t == "bit") type.bit = true, type.scalar = ScalarType::u8;
  else if (t == "unsigned_char") type.scalar = ScalarType::u8;
  else if (t == "char" || t == "signed_char") type.scalar = ScalarType::i8;
  else if (t == "unsigned_short") type.scalar = ScalarType::u16;
  else if (t == "short") type.scalar = ScalarType::i16;
  else if (t == "unsigned_int") type.scalar = ScalarType::u32;
  else if (t == "int") type.scalar = ScalarType::i32;
  // VTK writes vtkIdType as 32-bit int in legacy files; long as the LP64 8 bytes.
  else if (t == "vtkidtype") type.scalar = ScalarType::i32;
  else if (t == "unsigned_long" || t == "vtktypeuint64") type.scalar = ScalarType::u64;
  else if (t == "long" || t == "vtktypeint64") type.scalar = ScalarType::i64;
  else if (t == "float") type.scalar = ScalarType::f32;
  else if (t == "double") type.scalar = ScalarType::f64;
  else if (t == "string" || t == "utf8_string" || t == "variant") type.string = true;
  else return std::nullopt;
  return type;
}

// A point array with three components: a candidate for the vectors to read.
struct VectorCandidate {
  std::string name, kind;  // kind: VECTORS, NORMALS, SCALARS, FIELD
  LegacyType type;
  std::size_t data_pos = 0, data_line = 0;  // where the values start
  std::string place;                        // the keyword's place, for messages
};

class LegacyVtkReader {
 public:
  LegacyVtkReader(const std::string& path, std::string_view bytes, std::string wanted)
      : path_(path), b_(bytes), wanted_(std::move(wanted)) {}

  FieldFileContents read() {
    read_preamble();
    std::string_view tok = token();
    while (!tok.empty() && upper(tok) == "FIELD") {  // dataset-less field data before DATASET
      skip_field_block();
      tok = token();
    }
    if (upper(tok) != "DATASET") fail(place(), "expected DATASET, found " + describe_token(tok));
    dataset_ = upper(require_token("the dataset type"));
    if (dataset_ != "STRUCTURED_POINTS" && dataset_ != "RECTILINEAR_GRID" && dataset_ != "STRUCTURED_GRID") {
      const bool known = dataset_ == "UNSTRUCTURED_GRID" || dataset_ == "POLYDATA" || dataset_ == "FIELD";
      fail(place(), "DATASET " + dataset_ + (known ? " is not supported yet" : " is not a legacy VTK dataset type") +
                        " (readable: STRUCTURED_POINTS, RECTILINEAR_GRID, STRUCTURED_GRID)");
    }
    read_geometry();
    read_attributes();
    return finish();
  }

 private:
  // ---- tokens and places ----------------------------------------------------
  // The next token; empty at the end of the file, where the place stays at the last
  // token so that "file ends" errors name the last line with content.
  std::string_view token() {
    while (pos_ < b_.size() && is_space(b_[pos_])) {
      if (b_[pos_] == '\n') ++line_;
      ++pos_;
    }
    if (pos_ == b_.size()) return {};
    tok_pos_ = pos_;
    tok_line_ = line_;
    while (pos_ < b_.size() && !is_space(b_[pos_])) ++pos_;
    return b_.substr(tok_pos_, pos_ - tok_pos_);
  }
  std::string_view require_token(const std::string& what) {
    std::string_view t = token();
    if (t.empty()) fail(place(), "file ends where " + what + " should be (truncated?)");
    return t;
  }
  // The rest of the current line, without its newline; moves past the newline.
  std::string_view line_rest() {
    std::size_t start = pos_;
    while (pos_ < b_.size() && b_[pos_] != '\n') ++pos_;
    std::string_view text = b_.substr(start, pos_ - start);
    if (pos_ < b_.size()) ++pos_, ++line_;
    if (!text.empty() && text.back() == '\r') text.remove_suffix(1);
    return text;
  }
  // Binary values begin after the newline that ends their keyword line (VTK reads
  // the rest of that line before reading the bytes).
  void skip_past_newline() { line_rest(); }

  std::string place() const { return binary_seen_ ? byte_place(tok_pos_) : line_place(tok_line_ + 1); }
  [[noreturn]] void fail(const std::string& where, const std::string& problem) const {
    throw InputError(path_, where, problem);
  }
  static std::string describe_token(std::string_view t) { return t.empty() ? "the end of the file" : quote_token(t); }

  std::int64_t require_int(const std::string& what, std::int64_t lo, std::int64_t hi) {
    std::string_view t = require_token(what);
    std::int64_t v = 0;
    if (!token_to_int(t, v)) fail(place(), what + ": expected a whole number, found " + quote_token(t));
    if (v < lo || v > hi)
      fail(place(), what + " is " + std::to_string(v) + ", outside [" + std::to_string(lo) + ", " +
                        std::to_string(hi) + "]");
    return v;
  }
  double require_double(const std::string& what) {
    std::string_view t = require_token(what);
    double v = 0;
    if (!token_to_double(t, v)) fail(place(), what + ": expected a number, found " + quote_token(t));
    return v;
  }
  LegacyType require_type(const std::string& what) {
    std::string_view t = require_token(what);
    auto type = parse_type(t);
    if (!type) fail(place(), quote_token(t) + " is not a legacy VTK data type (" + what + ")");
    return *type;
  }

  // ---- values -----------------------------------------------------------------
  // Walks over count values of type (validating them in ASCII files), keeping
  // nothing. Binary: count * size bytes after the keyword line's newline.
  void skip_values(double count, const LegacyType& type, const std::string& what) {
    if (type.string) fail(place(), what + ": string arrays are not supported");
    if (binary_) {
      skip_past_newline();
      const double bytes = type.bit ? std::ceil(count / 8) : count * double(scalar_size(type.scalar));
      take_bytes(bytes, what);
      return;
    }
    for (double i = 0; i < count; ++i) {
      std::string_view t = token();
      double v;
      if (t.empty())
        fail(place(), what + ": file ends after " + std::to_string(std::int64_t(i)) + " of " +
                          std::to_string(std::int64_t(count)) + " values (truncated?)");
      if (!token_to_double(t, v))
        fail(place(), what + ": expected value " + std::to_string(std::int64_t(i) + 1) + " of " +
                          std::to_string(std::int64_t(count)) + ", found " + quote_token(t));
    }
  }
  // Reserves bytes of binary data at the cursor; returns their offset.
  std::size_t take_bytes(double bytes, const std::string& what) {
    const std::size_t start = pos_;
    const double left = double(b_.size() - pos_);
    if (bytes > left)
      fail(byte_place(start), what + ": needs " + std::to_string(std::int64_t(bytes)) + " bytes, the file has " +
                                  std::to_string(std::int64_t(left)) + " left (truncated?)");
    pos_ += std::size_t(bytes);
    binary_seen_ = true;
    tok_pos_ = start;
    return start;
  }
  // count numbers at the cursor as doubles (coordinates).
  std::vector<double> read_doubles(std::size_t count, const LegacyType& type, const std::string& what) {
    if (type.string || type.bit) fail(place(), what + ": " + type.name + " values cannot be coordinates");
    std::vector<double> out;
    if (binary_) {
      skip_past_newline();
      const std::size_t size = scalar_size(type.scalar);
      const std::size_t at = take_bytes(double(count) * double(size), what);
      out.resize(count);
      for (std::size_t i = 0; i < count; ++i) out[i] = load_scalar(b_.data() + at + i * size, type.scalar, true);
      return out;
    }
    // Each ASCII value takes two bytes at least (a digit and a separator).
    out.reserve(std::min(count, (b_.size() - std::min(b_.size(), pos_)) / 2 + 1));
    for (std::size_t i = 0; i < count; ++i) {
      std::string_view t = token();
      double v = 0;
      if (t.empty())
        fail(place(), what + ": file ends after " + std::to_string(i) + " of " + std::to_string(count) +
                          " values (truncated?)");
      if (!token_to_double(t, v))
        fail(place(), what + ": expected value " + std::to_string(i + 1) + " of " + std::to_string(count) +
                          ", found " + quote_token(t));
      out.push_back(v);
    }
    return out;
  }

  // ---- file structure ---------------------------------------------------------
  void read_preamble() {
    tok_line_ = 0;
    std::string_view first = line_rest();
    const std::string_view magic = "# vtk DataFile Version";
    if (first.substr(0, magic.size()) != magic)
      fail(line_place(1), "not a legacy VTK file (the first line must be '# vtk DataFile Version x.x')");
    std::string_view v = first.substr(magic.size());
    while (!v.empty() && is_space(v.front())) v.remove_prefix(1);
    while (!v.empty() && is_space(v.back())) v.remove_suffix(1);
    const std::size_t dot = v.find('.');
    std::int64_t major = -1, minor = -1;
    if (dot == std::string_view::npos || !token_to_int(v.substr(0, dot), major) ||
        !token_to_int(v.substr(dot + 1), minor))
      fail(line_place(1), "cannot read the version number " + quote_token(v));
    if (major < 1 || major > 5 || (major == 5 && minor > 1))
      fail(line_place(1), "version " + std::string(v) + " is not supported (readable: 1.0 to 5.1)");
    version_ = std::string(v);
    line_rest();  // the title: free text
    tok_line_ = line_;
    std::string encoding = upper(line_rest());
    while (!encoding.empty() && is_space(encoding.back())) encoding.pop_back();
    while (!encoding.empty() && is_space(encoding.front())) encoding.erase(encoding.begin());
    if (encoding == "BINARY") binary_ = true;
    else if (encoding != "ASCII")
      fail(line_place(3), "the third line must say ASCII or BINARY, found " + quote_token(encoding));
  }

  void read_geometry() {
    for (std::string_view tok = token(); !tok.empty(); tok = token()) {
      const std::string key = upper(tok);
      const std::string where = place();
      if (key == "DIMENSIONS") {
        // The coordinates, points and data that follow are counted against the first.
        if (have_dims_) fail(where, "a second DIMENSIONS");
        std::int64_t n[3];
        for (int a = 0; a < 3; ++a) n[a] = require_int("DIMENSIONS", INT64_MIN, INT64_MAX);
        geometry_.dims = checked_dims(path_, where, n[0], n[1], n[2], sizeof(float));
        have_dims_ = true;
      } else if (key == "ORIGIN" && dataset_ == "STRUCTURED_POINTS") {
        double o[3];
        for (double& v : o) v = require_double("ORIGIN");
        geometry_.origin = {o[0], o[1], o[2]};
      } else if ((key == "SPACING" || key == "ASPECT_RATIO") && dataset_ == "STRUCTURED_POINTS") {
        double s[3];
        for (double& v : s) v = require_double(key);
        geometry_.spacing = {s[0], s[1], s[2]};
        spacing_place_ = where;
      } else if ((key == "X_COORDINATES" || key == "Y_COORDINATES" || key == "Z_COORDINATES") &&
                 dataset_ == "RECTILINEAR_GRID") {
        const int axis = key[0] - 'X';
        if (!have_dims_) fail(where, key + " before DIMENSIONS");
        const int expected = axis == 0 ? geometry_.dims.nx : axis == 1 ? geometry_.dims.ny : geometry_.dims.nz;
        const std::int64_t n = require_int(key + " count", 0, INT64_MAX);
        if (n != expected)
          fail(where, key + " has " + std::to_string(n) + " values, DIMENSIONS says " + std::to_string(expected));
        LegacyType type = require_type(key);
        geometry_.coords[axis] = read_doubles(std::size_t(n), type, key);
        check_coordinates(path_, where, char('x' + axis), geometry_.coords[axis]);
      } else if (key == "POINTS" && dataset_ == "STRUCTURED_GRID") {
        if (!have_dims_) fail(where, "POINTS before DIMENSIONS");
        const std::int64_t n = require_int("POINTS count", 0, INT64_MAX);
        if (std::size_t(n) != geometry_.dims.count())
          fail(where, "POINTS " + std::to_string(n) + " does not match DIMENSIONS (" +
                          std::to_string(geometry_.dims.count()) + " nodes)");
        check_memory(path_, where, 3.0 * double(n) * sizeof(double), "the node positions");
        LegacyType type = require_type("POINTS");
        points_ = read_doubles(3 * std::size_t(n), type, "POINTS");
        points_place_ = where;
      } else if (key == "FIELD") {
        skip_field_block();
      } else if (key == "METADATA") {
        skip_metadata();
      } else if (key == "POINT_DATA" || key == "CELL_DATA") {
        pending_ = key;
        return;
      } else {
        fail(where, "unexpected keyword " + quote_token(tok) + " in DATASET " + dataset_);
      }
    }
  }

  void read_attributes() {
    std::string key = pending_;
    std::string section;
    double count = 0;
    for (;;) {
      if (key.empty()) {
        std::string_view tok = token();
        if (tok.empty()) break;
        key = upper(tok);
      }
      const std::string where = place();
      if (key == "POINT_DATA" || key == "CELL_DATA") {
        if (!have_dims_) fail(where, key + " before DIMENSIONS");
        const std::int64_t n = require_int(key, 0, INT64_MAX);
        section = key == "POINT_DATA" ? "point" : "cell";
        if (section == "point") {
          if (std::size_t(n) != geometry_.dims.count())
            fail(where, "POINT_DATA " + std::to_string(n) + " does not match DIMENSIONS (" +
                            std::to_string(geometry_.dims.count()) + " nodes)");
          have_point_data_ = true;
        }
        count = double(n);
      } else if (section.empty()) {
        fail(where, "unexpected keyword " + quote_token(key) + " before POINT_DATA or CELL_DATA");
      } else if (key == "SCALARS") {
        std::string name = decode_percent_escapes(require_token("the SCALARS name"));
        LegacyType type = require_type("SCALARS " + name);
        std::int64_t ncomp = 1;
        std::string_view next = require_token("LOOKUP_TABLE");
        if (std::int64_t n; token_to_int(next, n)) {
          if (n < 1 || n > 4) fail(place(), "SCALARS " + name + ": " + std::to_string(n) + " components (1 to 4)");
          ncomp = n;
          next = require_token("LOOKUP_TABLE");
        }
        if (upper(next) != "LOOKUP_TABLE")
          fail(place(), "SCALARS " + name + ": expected LOOKUP_TABLE, found " + quote_token(next));
        require_token("the lookup table name");
        add_array(section, "SCALARS", name, type, ncomp, count, where);
      } else if (key == "LOOKUP_TABLE") {
        std::string name = decode_percent_escapes(require_token("the LOOKUP_TABLE name"));
        const std::int64_t size = require_int("LOOKUP_TABLE size", 0, INT64_MAX);
        LegacyType rgba{binary_ ? "unsigned_char" : "float", binary_ ? ScalarType::u8 : ScalarType::f32};
        skip_values(4.0 * double(size), rgba, "LOOKUP_TABLE " + name);
        arrays_.push_back(name + ": lookup table, " + std::to_string(size) + " colours");
      } else if (key == "COLOR_SCALARS") {
        std::string name = decode_percent_escapes(require_token("the COLOR_SCALARS name"));
        const std::int64_t ncomp = require_int("COLOR_SCALARS components", 1, 4);
        LegacyType colour{binary_ ? "unsigned_char" : "float", binary_ ? ScalarType::u8 : ScalarType::f32};
        add_array(section, "COLOR_SCALARS", name, colour, ncomp, count, where);
      } else if (key == "VECTORS" || key == "NORMALS") {
        std::string name = decode_percent_escapes(require_token("the " + key + " name"));
        LegacyType type = require_type(key + " " + name);
        add_array(section, key, name, type, 3, count, where);
      } else if (key == "TEXTURE_COORDINATES") {
        std::string name = decode_percent_escapes(require_token("the TEXTURE_COORDINATES name"));
        const std::int64_t dim = require_int("TEXTURE_COORDINATES dimension", 1, 3);
        LegacyType type = require_type("TEXTURE_COORDINATES " + name);
        add_array(section, key, name, type, dim, count, where);
      } else if (key == "TENSORS" || key == "TENSORS6") {
        std::string name = decode_percent_escapes(require_token("the " + key + " name"));
        LegacyType type = require_type(key + " " + name);
        add_array(section, key, name, type, key == "TENSORS" ? 9 : 6, count, where);
      } else if (key == "GLOBAL_IDS" || key == "PEDIGREE_IDS" || key == "EDGE_FLAGS") {
        std::string name = decode_percent_escapes(require_token("the " + key + " name"));
        LegacyType type = require_type(key + " " + name);
        add_array(section, key, name, type, 1, count, where);
      } else if (key == "FIELD") {
        skip_field_block(section);
      } else if (key == "METADATA") {
        skip_metadata();
      } else {
        fail(where, "unknown keyword " + quote_token(key) + " in " + (section == "point" ? "POINT_DATA" : "CELL_DATA"));
      }
      key.clear();
    }
  }

  // Records an attribute array and walks over its values.
  void add_array(const std::string& section, const std::string& kind, const std::string& name,
                 const LegacyType& type, std::int64_t ncomp, double count, const std::string& where) {
    std::string line = name + ": " + section + " " + kind + ", " + type.name;
    if (ncomp > 1) line += ", " + std::to_string(ncomp) + " components";
    arrays_.push_back(line);
    if (section == "point" && ncomp == 3) {
      // The values start after the keyword line in binary files, at the next token in ASCII.
      VectorCandidate c{name, kind, type, pos_, line_, where};
      if (binary_) {
        std::size_t p = pos_;
        while (p < b_.size() && b_[p] != '\n') ++p;
        c.data_pos = p < b_.size() ? p + 1 : p;
      }
      candidates_.push_back(c);
      candidate_rows_.push_back(arrays_.size() - 1);
    }
    skip_values(count * double(ncomp), type, kind + " " + name);
  }

  // FIELD name n, then n arrays "name ncomp ntuples type" + values (NULL_ARRAY: none).
  void skip_field_block(const std::string& section = "") {
    std::string field = decode_percent_escapes(require_token("the FIELD name"));
    const std::int64_t n = require_int("FIELD " + field + " array count", 0, INT64_MAX);
    for (std::int64_t a = 0; a < n; ++a) {
      std::string_view name_tok = require_token("a FIELD array name");
      const std::string where = place();
      if (upper(name_tok) == "NULL_ARRAY") continue;
      std::string name = decode_percent_escapes(name_tok);
      const std::int64_t ncomp = require_int("FIELD array " + name + " components", 0, INT64_MAX);
      const std::int64_t tuples = require_int("FIELD array " + name + " tuples", 0, INT64_MAX);
      LegacyType type = require_type("FIELD array " + name);
      if (section.empty() || (section == "point" && std::size_t(tuples) != geometry_.dims.count())) {
        skip_values(double(ncomp) * double(tuples), type, "FIELD array " + name);
        arrays_.push_back(name + ": field data, " + type.name + ", " + std::to_string(ncomp) + " components");
      } else {
        add_array(section, "FIELD", name, type, ncomp, double(tuples), where);
      }
      // 5.x may follow any array with a METADATA block.
      std::size_t save_pos = pos_, save_line = line_;
      if (upper(token()) == "METADATA") {
        skip_metadata();
      } else {
        pos_ = save_pos;
        line_ = save_line;
      }
    }
  }

  // METADATA (VTK 5.x): ASCII lines up to the first blank one.
  void skip_metadata() {
    line_rest();
    while (pos_ < b_.size()) {
      std::string_view l = line_rest();
      while (!l.empty() && is_space(l.back())) l.remove_suffix(1);
      while (!l.empty() && is_space(l.front())) l.remove_prefix(1);
      if (l.empty()) break;
    }
  }

  // ---- the result ---------------------------------------------------------------
  FieldFileContents finish() {
    if (!have_dims_) fail(place(), "no DIMENSIONS in the file");
    if (!have_point_data_) fail(place(), "no POINT_DATA: the file holds no vectors at the nodes");
    if (dataset_ == "RECTILINEAR_GRID") {
      for (int a = 0; a < 3; ++a)
        if (geometry_.coords[a].empty()) fail(place(), std::string(1, char('X' + a)) + "_COORDINATES missing");
      geometry_.uniform = false;
    } else if (dataset_ == "STRUCTURED_GRID") {
      if (points_.empty()) fail(place(), "STRUCTURED_GRID without POINTS");
    } else {
      check_uniform_geometry(path_, spacing_place_.empty() ? line_place(5) : spacing_place_, geometry_);
    }

    const VectorCandidate* chosen = nullptr;
    std::size_t chosen_row = 0;
    std::string names;
    for (std::size_t c = 0; c < candidates_.size(); ++c) {
      names += (names.empty() ? "" : ", ") + candidates_[c].name;
      const bool match = wanted_.empty() ? candidates_[c].kind == "VECTORS" : candidates_[c].name == wanted_;
      if (match && !chosen) chosen = &candidates_[c], chosen_row = candidate_rows_[c];
    }
    if (!chosen && wanted_.empty() && !candidates_.empty())
      chosen = &candidates_[0], chosen_row = candidate_rows_[0];  // no VECTORS: the first 3-component array
    if (!chosen) {
      if (!wanted_.empty())
        throw UsageError(path_ + ": vectors=" + wanted_ + ": no 3-component point array of that name (found: " +
                         (names.empty() ? "none" : names) + ")");
      fail(place(), "no VECTORS (or other 3-component array) in POINT_DATA");
    }
    if (chosen->type.scalar != ScalarType::f32 && chosen->type.scalar != ScalarType::f64)
      fail(chosen->place, chosen->kind + " " + chosen->name + " are " + chosen->type.name +
                              "; only float and double vectors can be read");
    const std::size_t n = 3 * geometry_.dims.count();
    VectorValues values;
    const bool is_double = chosen->type.scalar == ScalarType::f64;
    if (is_double)
      check_memory(path_, chosen->place, 2.0 * double(n) * sizeof(double), "the double vectors");
    if (binary_) {
      // The walk already proved the bytes are there.
      load_vectors(b_.data() + chosen->data_pos, n, chosen->type.scalar, true, values);
    } else {
      pos_ = chosen->data_pos;
      line_ = chosen->data_line;
      values.is_double = is_double;
      if (is_double) values.d.resize(n);
      else values.f.resize(n);
      for (std::size_t i = 0; i < n; ++i) {
        std::string_view t = token();
        const bool ok = is_double ? token_to_double(t, values.d[i]) : token_to_float(t, values.f[i]);
        if (!ok) fail(place(), chosen->kind + " " + chosen->name + ": " + quote_token(t) + " is not a number");
      }
    }
    arrays_[chosen_row] += " (read)";

    FieldFileContents out;
    out.field = dataset_ == "STRUCTURED_GRID"
                    ? make_curvilinear_field(path_, points_place_, geometry_.dims, std::move(points_), std::move(values))
                    : make_grid_field(geometry_, std::move(values));
    out.format = "legacy VTK " + version_ + (binary_ ? " BINARY" : " ASCII") + ", " + dataset_;
    out.arrays = std::move(arrays_);
    return out;
  }

  const std::string& path_;
  std::string_view b_;
  std::string wanted_;
  std::size_t pos_ = 0, line_ = 0;          // cursor; line_ counts newlines passed
  std::size_t tok_pos_ = 0, tok_line_ = 0;  // start of the last token
  bool binary_ = false, binary_seen_ = false;
  std::string version_, dataset_, pending_, spacing_place_, points_place_;
  std::vector<double> points_;  // STRUCTURED_GRID node positions
  GridGeometry geometry_;
  bool have_dims_ = false, have_point_data_ = false;
  std::vector<std::string> arrays_;
  std::vector<VectorCandidate> candidates_;
  std::vector<std::size_t> candidate_rows_;
};

}  // namespace

FieldFileContents read_vtk_legacy(const std::string& path, const FieldOptions& options) {
  check_options(path, options, {"vectors"}, "legacy VTK");
  const std::string bytes = read_file_bytes(path);
  auto it = options.find("vectors");
  LegacyVtkReader reader(path, bytes, it == options.end() ? "" : it->second);
  return reader.read();
}

}  // namespace flowscene::io

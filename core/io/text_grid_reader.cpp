// The text grid format of seed 001 (Li 2002, "Visualization of surfaces and 3D
// vector fields", sec. 3.2 "Input data format"):
//
//   nx ny nz          node counts
//   xmin xmax         x range (xmin < xmax); likewise y, then z
//   ymin ymax
//   zmin zmax
//   vx vy vz          nx*ny*nz lines; line l holds node (i, j, k) with
//   ...               l = k*nx*ny + j*nx + i, at x(i) = xmin + i*(xmax-xmin)/(nx-1)
//
// The format is line-oriented, so this reader is strict about lines (a line with two
// or four numbers is an error, named by its number); blank lines are skipped.
#include "io/field_readers.h"

#include "util/errors.h"

#include <algorithm>
#include <cmath>

namespace flowscene::io {

namespace {

// Splits the file into lines and lines into whitespace-separated tokens.
class LineTokens {
 public:
  explicit LineTokens(std::string_view bytes) : bytes_(bytes) {}

  // The next non-blank line's tokens; false at the end of the file.
  bool next(std::vector<std::string_view>& tokens) {
    while (pos_ < bytes_.size()) {
      std::size_t end = bytes_.find('\n', pos_);
      if (end == std::string_view::npos) end = bytes_.size();
      std::string_view text = bytes_.substr(pos_, end - pos_);
      pos_ = end + 1;
      ++line_;
      tokens.clear();
      std::size_t i = 0;
      while (i < text.size()) {
        while (i < text.size() && is_space(text[i])) ++i;
        std::size_t start = i;
        while (i < text.size() && !is_space(text[i])) ++i;
        if (i > start) tokens.push_back(text.substr(start, i - start));
      }
      if (!tokens.empty()) return true;
    }
    return false;
  }
  std::size_t line() const { return line_; }

 private:
  static bool is_space(char c) { return c == ' ' || c == '\t' || c == '\r' || c == '\v' || c == '\f'; }
  std::string_view bytes_;
  std::size_t pos_ = 0, line_ = 0;
};

}  // namespace

FieldFileContents read_text_grid(const std::string& path, const FieldOptions& options) {
  check_options(path, options, {}, "text grid");
  const std::string bytes = read_file_bytes(path);
  LineTokens lines(bytes);
  std::vector<std::string_view> tokens;

  auto expect_line = [&](std::size_t count, const char* what) {
    if (!lines.next(tokens))
      throw InputError(path, line_place(lines.line() + 1), std::string("file ends before the ") + what + " line");
    if (tokens.size() != count)
      throw InputError(path, line_place(lines.line()),
                       "expected " + std::to_string(count) + " numbers (" + what + "), found " +
                           std::to_string(tokens.size()));
  };

  expect_line(3, "nx ny nz");
  std::int64_t n[3];
  for (int a = 0; a < 3; ++a)
    if (!token_to_int(tokens[std::size_t(a)], n[a]))
      throw InputError(path, line_place(lines.line()),
                       quote_token(tokens[std::size_t(a)]) + " is not a whole number (node count " + "xyz"[a] + ")");
  GridGeometry geometry;
  geometry.dims = checked_dims(path, line_place(lines.line()), n[0], n[1], n[2], sizeof(float));

  const char* range_names[3] = {"xmin xmax", "ymin ymax", "zmin zmax"};
  double origin[3], spacing[3];
  for (int a = 0; a < 3; ++a) {
    expect_line(2, range_names[a]);
    double lo = 0, hi = 0;
    for (int e = 0; e < 2; ++e)
      if (!token_to_double(tokens[std::size_t(e)], e == 0 ? lo : hi))
        throw InputError(path, line_place(lines.line()), quote_token(tokens[std::size_t(e)]) + " is not a number");
    if (!std::isfinite(lo) || !std::isfinite(hi))
      throw InputError(path, line_place(lines.line()), std::string(range_names[a]) + ": coordinates must be finite");
    if (n[a] > 1 && !(lo < hi))
      throw InputError(path, line_place(lines.line()),
                       std::string(range_names[a]) + ": the minimum must be less than the maximum");
    if (n[a] == 1 && lo > hi)
      throw InputError(path, line_place(lines.line()),
                       std::string(range_names[a]) + ": the minimum must not exceed the maximum");
    origin[a] = lo;
    spacing[a] = n[a] > 1 ? (hi - lo) / double(n[a] - 1) : 1.0;  // a one-node axis has no spacing
  }
  geometry.origin = {origin[0], origin[1], origin[2]};
  geometry.spacing = {spacing[0], spacing[1], spacing[2]};
  check_uniform_geometry(path, line_place(lines.line()), geometry);

  const std::size_t nodes = geometry.dims.count();
  VectorValues values;
  // A vector takes at least 6 bytes of text, so a truncated file cannot make us reserve much.
  values.f.reserve(std::min(3 * nodes, bytes.size() / 2 + 3));
  for (std::size_t l = 0; l < nodes; ++l) {
    if (!lines.next(tokens))
      throw InputError(path, line_place(lines.line() + 1),
                       "file ends after " + std::to_string(l) + " of " + std::to_string(nodes) +
                           " vectors (nx*ny*nz); truncated?");
    if (tokens.size() != 3)
      throw InputError(path, line_place(lines.line()),
                       "expected 3 numbers (vx vy vz), found " + std::to_string(tokens.size()));
    for (auto t : tokens) {
      float v = 0;
      if (!token_to_float(t, v)) throw InputError(path, line_place(lines.line()), quote_token(t) + " is not a number");
      values.f.push_back(v);
    }
  }
  if (lines.next(tokens))
    throw InputError(path, line_place(lines.line()),
                     "more data after the " + std::to_string(nodes) + " vectors that nx*ny*nz announces");

  FieldFileContents out;
  out.field = make_grid_field(geometry, std::move(values));
  out.format = "text grid (seed 001: nx ny nz, coordinate ranges, one vx vy vz line per node)";
  out.arrays = {"vectors: one per node, text (read)"};
  return out;
}

}  // namespace flowscene::io

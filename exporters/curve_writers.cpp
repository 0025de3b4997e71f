#include "exporters/curve_writers.h"

#include "util/format_number.h"
#include "util/write_file.h"

#include <bit>
#include <charconv>
#include <cstdio>
#include <cstring>
#include <sstream>

namespace flowscene {

void write_curves_csv(const std::filesystem::path& path, const CurveSet& curves) {
  // 10,000 traced curves (1.24 M points): `flowscene trace` 2.9-3.6 -> 1.6-2.0 s
  // against snprintf, the same bytes.
  std::string out = "curve,x,y,z,arclength,speed\n";
  out.reserve(out.size() + 64 * curves.points());
  char line[256];
  for (std::size_t c = 0; c < curves.curves(); ++c)
    for (std::size_t i = curves.begin(c); i < curves.end(c); ++i) {
      const Point3& p = curves.positions[i];
      char* at = std::to_chars(line, line + 32, c).ptr;
      for (double v : {p.x, p.y, p.z, curves.arc_length[i], curves.speed[i]}) {
        *at++ = ',';
        at = write_general(at, v, 9);
      }
      *at++ = '\n';
      out.append(line, std::size_t(at - line));
    }
  write_file_atomic(path, out);
}

namespace {

static_assert(std::endian::native == std::endian::little, "the .vtp writer emits little-endian data");

// Collects appended-data arrays: each is a 64-bit byte count followed by the bytes.
class AppendedData {
 public:
  template <typename Array>  // a std::vector of any allocator
  std::size_t add(const Array& values) {
    using T = typename Array::value_type;
    std::size_t offset = bytes_.size();
    std::uint64_t n = values.size() * sizeof(T);
    bytes_.append(reinterpret_cast<const char*>(&n), sizeof n);
    bytes_.append(reinterpret_cast<const char*>(values.data()), n);
    return offset;
  }
  const std::string& bytes() const { return bytes_; }

 private:
  std::string bytes_;
};

}  // namespace

void write_curves_vtp(const std::filesystem::path& path, const CurveSet& curves,
                      const std::vector<double>* estimated_error) {
  AppendedData data;
  std::vector<float> points(3 * curves.points());
  for (std::size_t i = 0; i < curves.points(); ++i) {
    points[3 * i] = float(curves.positions[i].x);
    points[3 * i + 1] = float(curves.positions[i].y);
    points[3 * i + 2] = float(curves.positions[i].z);
  }
  std::vector<std::int64_t> connectivity(curves.points()), offsets(curves.curves());
  for (std::size_t i = 0; i < curves.points(); ++i) connectivity[i] = std::int64_t(i);
  for (std::size_t c = 0; c < curves.curves(); ++c) offsets[c] = std::int64_t(curves.end(c));
  std::vector<std::int32_t> term(curves.curves()), term_start(curves.curves());
  for (std::size_t c = 0; c < curves.curves(); ++c) {
    term[c] = std::int32_t(curves.termination[c]);
    term_start[c] = std::int32_t(curves.termination_start[c]);
  }

  std::ostringstream x;
  x << "<?xml version=\"1.0\"?>\n"
    << "<VTKFile type=\"PolyData\" version=\"1.0\" byte_order=\"LittleEndian\" header_type=\"UInt64\">\n"
    << "  <PolyData>\n";
  // Termination codes, named once for readers of the file.
  std::string names;
  for (int t = 0; t < termination_count; ++t) names += std::to_string(t) + "=" + to_string(Termination(t)) + " ";
  x << "    <!-- termination codes: " << names << "-->\n";
  x << "    <Piece NumberOfPoints=\"" << curves.points() << "\" NumberOfLines=\"" << curves.curves() << "\">\n";
  x << "      <Points>\n        <DataArray type=\"Float32\" NumberOfComponents=\"3\" format=\"appended\" offset=\""
    << data.add(points) << "\"/>\n      </Points>\n";
  x << "      <Lines>\n"
    << "        <DataArray type=\"Int64\" Name=\"connectivity\" format=\"appended\" offset=\"" << data.add(connectivity)
    << "\"/>\n"
    << "        <DataArray type=\"Int64\" Name=\"offsets\" format=\"appended\" offset=\"" << data.add(offsets)
    << "\"/>\n      </Lines>\n";
  x << "      <PointData Scalars=\"speed\">\n";
  for (auto [name, values] : {std::pair{"arclength", &curves.arc_length}, std::pair{"speed", &curves.speed},
                              std::pair{"time", &curves.time}})
    x << "        <DataArray type=\"Float64\" Name=\"" << name << "\" format=\"appended\" offset=\""
      << data.add(*values) << "\"/>\n";
  x << "      </PointData>\n      <CellData>\n";
  x << "        <DataArray type=\"Int32\" Name=\"termination\" format=\"appended\" offset=\"" << data.add(term)
    << "\"/>\n";
  x << "        <DataArray type=\"Int32\" Name=\"termination_start\" format=\"appended\" offset=\""
    << data.add(term_start) << "\"/>\n";
  if (estimated_error)
    x << "        <DataArray type=\"Float64\" Name=\"estimated_error\" format=\"appended\" offset=\""
      << data.add(*estimated_error) << "\"/>\n";
  x << "      </CellData>\n    </Piece>\n  </PolyData>\n  <AppendedData encoding=\"raw\">\n   _";
  std::string text = x.str();
  text += data.bytes();
  text += "\n  </AppendedData>\n</VTKFile>\n";
  write_file_atomic(path, text);
}

}  // namespace flowscene

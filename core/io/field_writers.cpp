// write_field_file(): uniform and rectilinear grids to .vti, .vtr, .vtk, .vdb and
// .raw (+ sidecar); one-block curvilinear grids to .vts and .vtk (STRUCTURED_GRID). Formats as in the readers beside this file; every writer builds
// the whole file in memory (or lets OpenVDB write a temporary) and renames it into
// place, so a failed write leaves nothing behind.
#include "io/field_io.h"
#include "io/vdb_writer.h"

#include "field/curvilinear_grid.h"
#include "field/rectilinear_grid.h"
#include "field/uniform_grid.h"
#include "util/errors.h"
#include "util/file_extension.h"
#include "util/write_file.h"

#include <nlohmann/json.hpp>
#include <openvdb/io/File.h>
#include <openvdb/openvdb.h>

#include <algorithm>
#include <bit>
#include <charconv>
#include <cmath>
#include <cstring>
#include <fstream>

namespace flowscene {

namespace {

// The grid to write, whatever its class: geometry plus interleaved values.
struct GridToWrite {
  GridDims dims;
  bool uniform = true;          // a UniformGrid: origin + (i,j,k) * spacing
  bool nearly_uniform = true;   // rectilinear, but uniform to 1e-9 of the spacing (can be ImageData)
  Point3 origin;
  Vec3 spacing{1, 1, 1};
  std::vector<double> coords[3];  // every axis, uniform or not
  const float* f = nullptr;       // exactly one of f, d
  const double* d = nullptr;
  std::size_t values() const { return 3 * dims.count(); }
};

// Coordinates equal to first + i * h within 1e-9 of h (RectilinearGridT's own test).
bool axis_uniform(const std::vector<double>& c, double& first, double& h) {
  first = c.front();
  h = c.size() > 1 ? (c.back() - c.front()) / double(c.size() - 1) : 1.0;
  for (std::size_t i = 1; i < c.size(); ++i)
    if (std::fabs((c[i] - c[i - 1]) - h) > 1e-9 * h) return false;
  return true;
}

template <typename Real>
GridToWrite from_rectilinear(const RectilinearGridT<Real>& g) {
  GridToWrite w;
  w.dims = {g.nx(), g.ny(), g.nz()};
  w.uniform = false;  // keep the exact coordinates wherever the format can hold them
  double o[3], s[3];
  for (int a = 0; a < 3; ++a) {
    w.coords[a] = g.coords(a);
    w.nearly_uniform = axis_uniform(w.coords[a], o[a], s[a]) && w.nearly_uniform;
  }
  w.origin = {o[0], o[1], o[2]};
  w.spacing = {s[0], s[1], s[2]};
  if constexpr (sizeof(Real) == 4) w.f = g.data().data();
  else w.d = g.data().data();
  return w;
}

GridToWrite grid_to_write(const Field& field, const std::string& path) {
  if (const auto* u = dynamic_cast<const UniformGrid*>(&field)) {
    GridToWrite w;
    w.dims = u->dims();
    w.origin = u->origin();
    w.spacing = u->spacing();
    const int n[3] = {w.dims.nx, w.dims.ny, w.dims.nz};
    for (int a = 0; a < 3; ++a)
      for (int i = 0; i < n[a]; ++i) w.coords[a].push_back(w.origin[a] + i * w.spacing[a]);
    w.f = u->data().data();
    return w;
  }
  if (const auto* r = dynamic_cast<const RectilinearGridT<float>*>(&field)) return from_rectilinear(*r);
  if (const auto* r = dynamic_cast<const RectilinearGridT<double>*>(&field)) return from_rectilinear(*r);
  throw UsageError(path + ": cannot write this field (" + field.describe() +
                   "); only uniform and rectilinear grids can be written");
}

// Shortest text that reads back as the same double.
std::string number(double v) {
  char text[32];
  auto [end, ec] = std::to_chars(text, text + sizeof text, v);
  return ec == std::errc() ? std::string(text, end) : std::to_string(v);
}
std::string triple(double a, double b, double c) { return number(a) + " " + number(b) + " " + number(c); }

template <typename T>
void append_scalars(std::string& out, const T* v, std::size_t n, bool big_endian) {
  const std::size_t at = out.size();
  out.resize(at + n * sizeof(T));
  std::memcpy(out.data() + at, v, n * sizeof(T));
  if (big_endian != (std::endian::native == std::endian::big))
    for (std::size_t i = 0; i < n; ++i) std::reverse(out.data() + at + i * sizeof(T), out.data() + at + (i + 1) * sizeof(T));
}

void append_values(std::string& out, const GridToWrite& g, bool big_endian) {
  if (g.f) append_scalars(out, g.f, g.values(), big_endian);
  else append_scalars(out, g.d, g.values(), big_endian);
}

std::string extent(const GridDims& d) {
  return "0 " + std::to_string(d.nx - 1) + " 0 " + std::to_string(d.ny - 1) + " 0 " + std::to_string(d.nz - 1);
}

// VTK XML, appended raw: every array is a UInt64 byte count followed by its bytes.
std::string vtk_xml_bytes(const GridToWrite& g, bool rectilinear) {
  const std::string type = rectilinear ? "RectilinearGrid" : "ImageData";
  const std::string value_type = g.f ? "Float32" : "Float64";
  const std::uint64_t vector_bytes = g.values() * (g.f ? 4 : 8);
  std::string x = "<?xml version=\"1.0\"?>\n<VTKFile type=\"" + type +
                  "\" version=\"1.0\" byte_order=\"LittleEndian\" header_type=\"UInt64\">\n  <" + type +
                  " WholeExtent=\"" + extent(g.dims) + "\"";
  if (!rectilinear)
    x += " Origin=\"" + triple(g.origin.x, g.origin.y, g.origin.z) + "\" Spacing=\"" +
         triple(g.spacing.x, g.spacing.y, g.spacing.z) + "\"";
  x += ">\n    <Piece Extent=\"" + extent(g.dims) + "\">\n      <PointData Vectors=\"velocity\">\n" +
       "        <DataArray type=\"" + value_type +
       "\" Name=\"velocity\" NumberOfComponents=\"3\" format=\"appended\" offset=\"0\"/>\n      </PointData>\n";
  if (rectilinear) {
    std::uint64_t offset = 8 + vector_bytes;
    x += "      <Coordinates>\n";
    const char* names[3] = {"x", "y", "z"};
    for (int a = 0; a < 3; ++a) {
      x += std::string("        <DataArray type=\"Float64\" Name=\"") + names[a] +
           "\" NumberOfComponents=\"1\" format=\"appended\" offset=\"" + std::to_string(offset) + "\"/>\n";
      offset += 8 + 8 * g.coords[a].size();
    }
    x += "      </Coordinates>\n";
  }
  x += "    </Piece>\n  </" + type + ">\n  <AppendedData encoding=\"raw\">\n   _";
  append_scalars(x, &vector_bytes, 1, false);
  append_values(x, g, false);
  if (rectilinear)
    for (int a = 0; a < 3; ++a) {
      const std::uint64_t n = 8 * g.coords[a].size();
      append_scalars(x, &n, 1, false);
      append_scalars(x, g.coords[a].data(), g.coords[a].size(), false);
    }
  x += "\n  </AppendedData>\n</VTKFile>\n";
  return x;
}

// Legacy VTK 3.0 BINARY: big-endian, as the format requires.
std::string vtk_legacy_bytes(const GridToWrite& g) {
  std::string v = "# vtk DataFile Version 3.0\nflowscene field\nBINARY\n";
  const std::string dims =
      "DIMENSIONS " + std::to_string(g.dims.nx) + " " + std::to_string(g.dims.ny) + " " + std::to_string(g.dims.nz) + "\n";
  if (g.uniform) {
    v += "DATASET STRUCTURED_POINTS\n" + dims + "ORIGIN " + triple(g.origin.x, g.origin.y, g.origin.z) +
         "\nSPACING " + triple(g.spacing.x, g.spacing.y, g.spacing.z) + "\n";
  } else {
    v += "DATASET RECTILINEAR_GRID\n" + dims;
    const char* keys[3] = {"X_COORDINATES", "Y_COORDINATES", "Z_COORDINATES"};
    for (int a = 0; a < 3; ++a) {
      v += std::string(keys[a]) + " " + std::to_string(g.coords[a].size()) + " double\n";
      append_scalars(v, g.coords[a].data(), g.coords[a].size(), true);
      v += "\n";
    }
  }
  v += "POINT_DATA " + std::to_string(g.dims.count()) + "\nVECTORS velocity " + (g.f ? "float" : "double") + "\n";
  append_values(v, g, true);
  v += "\n";
  return v;
}

// One key per line, each value on its line: readable, and short for uniform grids.
std::string sidecar_text(const nlohmann::ordered_json& meta) {
  std::string text = "{";
  for (auto it = meta.begin(); it != meta.end(); ++it)
    text += std::string(it == meta.begin() ? "\n" : ",\n") + "  " + nlohmann::json(it.key()).dump() + ": " + it->dump();
  return text + "\n}\n";
}

void write_raw(const GridToWrite& g, const std::string& path) {
  std::string bytes;
  append_values(bytes, g, false);
  nlohmann::ordered_json meta;
  meta["dims"] = {g.dims.nx, g.dims.ny, g.dims.nz};
  if (g.uniform) {
    meta["origin"] = {g.origin.x, g.origin.y, g.origin.z};
    meta["spacing"] = {g.spacing.x, g.spacing.y, g.spacing.z};
  } else {
    meta["x"] = g.coords[0];
    meta["y"] = g.coords[1];
    meta["z"] = g.coords[2];
  }
  meta["dtype"] = g.f ? "float32" : "float64";
  meta["byte_order"] = "little";
  meta["components"] = 3;
  const std::string sidecar = path + ".json";
  bool sidecar_written = false;
  try {
    // The sidecar lands first, the data last: a reader never finds data without metadata.
    write_via_temp(path, [&](const std::filesystem::path& tmp) {
      std::ofstream out(tmp, std::ios::binary);
      out.write(bytes.data(), std::streamsize(bytes.size()));
      out.close();
      if (!out) throw RunError(path + ": cannot write");
      write_file_atomic(sidecar, sidecar_text(meta));
      sidecar_written = true;
    });
  } catch (...) {
    std::error_code ec;
    if (sidecar_written) std::filesystem::remove(sidecar, ec);
    throw;
  }
}

void write_vdb_field(const Field& field, const std::string& path) {
  const auto* u = dynamic_cast<const UniformGrid*>(&field);
  if (!u)
    throw UsageError(path + ": OpenVDB grids are uniform; write this " + field.describe() +
                     " field as .vtk, .vtr or .raw instead");
  openvdb::initialize();
  auto grid = openvdb::Vec3SGrid::create(openvdb::Vec3f(0.0f));
  grid->setName("velocity");
  auto xf = openvdb::math::Transform::createLinearTransform(1.0);
  const Vec3 h = u->spacing();
  const Point3 o = u->origin();
  xf->postScale(openvdb::Vec3d(h.x, h.y, h.z));
  xf->postTranslate(openvdb::Vec3d(o.x, o.y, o.z));
  grid->setTransform(xf);
  const GridDims d = u->dims();
  auto access = grid->getAccessor();
  // Every node is active, zero or not, so the active bounding box is the whole grid.
  for (int k = 0; k < d.nz; ++k)
    for (int j = 0; j < d.ny; ++j)
      for (int i = 0; i < d.nx; ++i) {
        const auto v = u->node(i, j, k);
        access.setValueOn(openvdb::Coord(i, j, k), openvdb::Vec3f(v[0], v[1], v[2]));
      }
  // Through write_vdb, which replaces OpenVDB's random file UUID with a content
  // hash, so converting the same field twice gives the same bytes.
  write_vdb(path, {grid});
}

// A one-block curvilinear grid: XML StructuredGrid (appended raw, positions as
// Float64) or legacy STRUCTURED_GRID (big-endian binary).
void write_structured_grid(const CurvilinearGrid& grid, const std::string& path, const std::string& ext) {
  if (grid.blocks().size() != 1)
    throw UsageError(path + ": " + grid.describe() + " has several blocks; VTK structured grids hold one");
  const CurvilinearBlock& b = grid.blocks()[0];
  const std::size_t n = b.dims.count();
  if (ext == ".vtk") {
    std::string v = "# vtk DataFile Version 3.0\nflowscene field\nBINARY\nDATASET STRUCTURED_GRID\nDIMENSIONS " +
                    std::to_string(b.dims.nx) + " " + std::to_string(b.dims.ny) + " " + std::to_string(b.dims.nz) +
                    "\nPOINTS " + std::to_string(n) + " double\n";
    append_scalars(v, b.xyz.data(), b.xyz.size(), true);
    v += "\nPOINT_DATA " + std::to_string(n) + "\nVECTORS velocity float\n";
    append_scalars(v, b.vectors.data(), b.vectors.size(), true);
    v += "\n";
    return write_file_atomic(path, v);
  }
  if (ext != ".vts") throw UsageError(path + ": a curvilinear grid can be written as .vts or .vtk");
  const std::uint64_t vector_bytes = 4 * b.vectors.size(), point_bytes = 8 * b.xyz.size();
  std::string x = "<?xml version=\"1.0\"?>\n<VTKFile type=\"StructuredGrid\" version=\"1.0\" "
                  "byte_order=\"LittleEndian\" header_type=\"UInt64\">\n  <StructuredGrid WholeExtent=\"" +
                  extent(b.dims) + "\">\n    <Piece Extent=\"" + extent(b.dims) +
                  "\">\n      <PointData Vectors=\"velocity\">\n        <DataArray type=\"Float32\" Name=\"velocity\" "
                  "NumberOfComponents=\"3\" format=\"appended\" offset=\"0\"/>\n      </PointData>\n      <Points>\n"
                  "        <DataArray type=\"Float64\" Name=\"Points\" NumberOfComponents=\"3\" format=\"appended\" "
                  "offset=\"" + std::to_string(8 + vector_bytes) + "\"/>\n      </Points>\n    </Piece>\n  </StructuredGrid>\n"
                  "  <AppendedData encoding=\"raw\">\n   _";
  append_scalars(x, &vector_bytes, 1, false);
  append_scalars(x, b.vectors.data(), b.vectors.size(), false);
  append_scalars(x, &point_bytes, 1, false);
  append_scalars(x, b.xyz.data(), b.xyz.size(), false);
  x += "\n  </AppendedData>\n</VTKFile>\n";
  write_file_atomic(path, x);
}

}  // namespace

void write_field_file(const Field& field, const std::string& path) {
  const std::string ext = lower_extension(path);
  if (const auto* c = dynamic_cast<const CurvilinearGrid*>(&field)) return write_structured_grid(*c, path, ext);
  if (ext == ".vdb") return write_vdb_field(field, path);
  if (ext == ".vts") throw UsageError(path + ": StructuredGrid (.vts) holds curvilinear grids; write this field as .vti or .vtr");
  if (ext != ".vti" && ext != ".vtr" && ext != ".vtk" && ext != ".raw")
    throw UsageError(path + ": cannot tell the format from the extension '" + ext +
                     "' (known: .vti, .vtr, .vtk, .vdb, .raw)");
  const GridToWrite g = grid_to_write(field, path);
  if (ext == ".vti") {
    if (!g.nearly_uniform)
      throw UsageError(path + ": VTK ImageData (.vti) is uniform; write this rectilinear field as .vtr, .vtk or .raw");
    write_file_atomic(path, vtk_xml_bytes(g, false));
  } else if (ext == ".vtr") {
    write_file_atomic(path, vtk_xml_bytes(g, true));
  } else if (ext == ".vtk") {
    write_file_atomic(path, vtk_legacy_bytes(g));
  } else {
    write_raw(g, path);
  }
}

}  // namespace flowscene

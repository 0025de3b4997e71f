// read_field_file() and describe_field_file(): pick the reader, then report.
#include "io/field_io.h"

#include "field/curvilinear_grid.h"
#include "field/rectilinear_grid.h"
#include "field/uniform_grid.h"
#include "io/field_readers.h"
#include "io/plot3d.h"
#include "util/errors.h"
#include "util/file_extension.h"

#include <algorithm>
#include <cctype>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <limits>
#include <new>
#include <sstream>

namespace flowscene {

namespace {

using io::FieldFileContents;

// The reader for path: magic bytes first (they do not lie), then the extension.
FieldFileContents read_contents_by_format(const std::string& path, const std::map<std::string, std::string>& options) {
  std::error_code ec;
  if (!std::filesystem::exists(path, ec)) throw InputError(path, "", "no such file");
  const std::string ext = lower_extension(path);
  if (ext == ".raw") return io::read_raw_sidecar(path, options);  // no header to sniff
  // PLOT3D has no magic bytes: its extensions, a solution option, or sizes that add up.
  if (ext == ".xyz" || ext == ".x" || ext == ".g" || ext == ".grd" || ext == ".p3d" || options.count("q"))
    return io::read_plot3d_field(path, options);

  std::string head(64, '\0');
  {
    std::ifstream in(path, std::ios::binary);
    if (!in) throw InputError(path, "", "cannot open");
    in.read(head.data(), std::streamsize(head.size()));
    head.resize(std::size_t(in.gcount()));
  }
  std::size_t first = 0;
  if (head.compare(0, 3, "\xEF\xBB\xBF") == 0) first = 3;  // UTF-8 byte order mark
  while (first < head.size() && std::isspace(static_cast<unsigned char>(head[first]))) ++first;
  const std::string_view text = std::string_view(head).substr(first);

  if (head.compare(0, 22, "# vtk DataFile Version") == 0) return io::read_vtk_legacy(path, options);
  if (text.rfind("<?xml", 0) == 0 || text.rfind("<VTKFile", 0) == 0) return io::read_vtk_xml(path, options);
  if (head.compare(0, 4, " BDV") == 0) return io::read_vdb_field(path, options);  // OpenVDB's magic, little-endian
  if (ext == ".vtk") return io::read_vtk_legacy(path, options);  // it will say what is wrong
  if (ext == ".vti" || ext == ".vtr" || ext == ".vts") return io::read_vtk_xml(path, options);
  if (ext == ".vdb") return io::read_vdb_field(path, options);
  if (ext == ".txt" || ext == ".dat" || (!text.empty() && std::isdigit(static_cast<unsigned char>(text[0]))))
    return io::read_text_grid(path, options);
  if (io::looks_like_plot3d_grid(path)) return io::read_plot3d_field(path, options);
  throw InputError(path, "", "unknown field file format (readable: .txt/.dat text grids, .vtk, .vti, .vtr, .vts, .raw, "
                             ".vdb, PLOT3D grids with ?q=SOLUTION)");
}

// Readers check every declared size against this machine's memory before they
// allocate it, but a process may be allowed less (ulimit, containers): the
// refusal still names the file.
FieldFileContents read_contents(const std::string& path, const std::map<std::string, std::string>& options) {
  try {
    return read_contents_by_format(path, options);
  } catch (const std::bad_alloc&) {
    throw InputError(path, "", "not enough memory to read it");
  }
}

std::string g6(double v) {
  char text[32];
  std::snprintf(text, sizeof text, "%g", v);
  return text;
}

// Smallest and largest spacing along one axis.
std::string spacing_range(const std::vector<double>& c) {
  if (c.size() < 2) return "-";
  double lo = std::numeric_limits<double>::infinity(), hi = 0;
  for (std::size_t i = 1; i < c.size(); ++i) lo = std::min(lo, c[i] - c[i - 1]), hi = std::max(hi, c[i] - c[i - 1]);
  return g6(lo) == g6(hi) ? g6(lo) : g6(lo) + ".." + g6(hi);
}

template <typename Container>
void magnitude_range(const Container& data, double& lo, double& hi, std::size_t& holes) {
  for (std::size_t i = 0; i + 2 < data.size(); i += 3) {
    const double m = std::sqrt(double(data[i]) * data[i] + double(data[i + 1]) * data[i + 1] +
                               double(data[i + 2]) * data[i + 2]);
    if (!std::isfinite(m)) {
      ++holes;
      continue;
    }
    lo = std::min(lo, m);
    hi = std::max(hi, m);
  }
}

}  // namespace

std::unique_ptr<Field> read_field_file(const std::string& path, const std::map<std::string, std::string>& options) {
  return read_contents(path, options).field;
}

std::string describe_field_file(const std::string& path, const std::map<std::string, std::string>& options) {
  FieldFileContents c = read_contents(path, options);
  std::ostringstream s;
  const Bounds3 b = c.field->bounds();
  double lo = std::numeric_limits<double>::infinity(), hi = -lo;
  std::size_t holes = 0;
  s << "file     " << path << "\n";
  s << "format   " << c.format << "\n";
  if (const auto* u = dynamic_cast<const UniformGrid*>(c.field.get())) {
    const GridDims d = u->dims();
    s << "grid     uniform " << d.nx << " x " << d.ny << " x " << d.nz << " (" << d.count() << " nodes)\n";
    s << "bounds   [" << g6(b.min.x) << ", " << g6(b.max.x) << "] x [" << g6(b.min.y) << ", " << g6(b.max.y)
      << "] x [" << g6(b.min.z) << ", " << g6(b.max.z) << "]\n";
    s << "spacing  " << g6(u->spacing().x) << " x " << g6(u->spacing().y) << " x " << g6(u->spacing().z) << "\n";
    s << "storage  float32\n";
    magnitude_range(u->data(), lo, hi, holes);
  } else if (const auto* cg = dynamic_cast<const CurvilinearGrid*>(c.field.get())) {
    std::size_t nodes = 0;
    for (const auto& blk : cg->blocks()) nodes += blk.dims.count();
    s << "grid     " << cg->describe() << " (" << nodes << " nodes, " << cg->cell_count() << " cells)\n";
    s << "bounds   [" << g6(b.min.x) << ", " << g6(b.max.x) << "] x [" << g6(b.min.y) << ", " << g6(b.max.y)
      << "] x [" << g6(b.min.z) << ", " << g6(b.max.z) << "]\n";
    s << "storage  positions float64, vectors float32\n";
    for (const auto& blk : cg->blocks()) magnitude_range(blk.vectors, lo, hi, holes);
    for (std::size_t n = 0; n < cg->scalar_names().size(); ++n) {
      double slo = std::numeric_limits<double>::infinity(), shi = -slo;
      for (const auto& blk : cg->blocks())
        for (float v : blk.scalars[n])
          if (std::isfinite(v)) slo = std::min(slo, double(v)), shi = std::max(shi, double(v));
      s << (n == 0 ? "scalars  " : "         ") << cg->scalar_names()[n] << " "
        << (slo <= shi ? g6(slo) + " .. " + g6(shi) : std::string("no finite values")) << "\n";
    }
    if (const auto fs = cg->free_stream())
      s << "v_inf    (" << g6(fs->x) << ", " << g6(fs->y) << ", " << g6(fs->z) << "), from the solution header\n";
  } else {
    const auto* rf = dynamic_cast<const RectilinearGridT<float>*>(c.field.get());
    const auto* rd = dynamic_cast<const RectilinearGridT<double>*>(c.field.get());
    const int nx = rf ? rf->nx() : rd->nx(), ny = rf ? rf->ny() : rd->ny(), nz = rf ? rf->nz() : rd->nz();
    auto coords = [&](int a) -> const std::vector<double>& { return rf ? rf->coords(a) : rd->coords(a); };
    s << "grid     rectilinear " << nx << " x " << ny << " x " << nz << " ("
      << std::size_t(nx) * std::size_t(ny) * std::size_t(nz) << " nodes)\n";
    s << "bounds   [" << g6(b.min.x) << ", " << g6(b.max.x) << "] x [" << g6(b.min.y) << ", " << g6(b.max.y)
      << "] x [" << g6(b.min.z) << ", " << g6(b.max.z) << "]\n";
    s << "spacing  x " << spacing_range(coords(0)) << ", y " << spacing_range(coords(1)) << ", z "
      << spacing_range(coords(2)) << "\n";
    s << "storage  " << (rf ? "float32" : "float64") << "\n";
    if (rf) magnitude_range(rf->data(), lo, hi, holes);
    else magnitude_range(rd->data(), lo, hi, holes);
  }
  for (std::size_t i = 0; i < c.arrays.size(); ++i) s << (i == 0 ? "arrays   " : "         ") << c.arrays[i] << "\n";
  if (lo <= hi) s << "|v|      " << g6(lo) << " .. " << g6(hi);
  else s << "|v|      no finite vectors";
  if (holes > 0) s << " (" << holes << " nodes NaN or Inf)";
  s << "\n";
  return s.str();
}

}  // namespace flowscene

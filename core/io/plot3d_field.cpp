// PLOT3D files as a Field: the grid's blocks become a CurvilinearGrid whose vectors
// are the velocity momentum / density, with the solution's density, pressure and
// Mach number beside them (ideal gas, gamma = 1.4).
#include "io/field_readers.h"
#include "io/plot3d.h"

#include "field/curvilinear_grid.h"
#include "util/errors.h"

#include <cmath>
#include <cstdio>
#include <filesystem>
#include <limits>
#include <numbers>

namespace flowscene::io {

namespace {

constexpr double gamma_air = 1.4;

std::string describe_format(const Plot3DFormat& f, bool grid) {
  std::string s = f.ascii ? "ASCII" : std::string(f.big_endian ? "big-endian" : "little-endian") +
                                          (f.records ? ", Fortran records" : ", no record markers");
  s += f.multi_block ? ", multi-block" : ", single block";
  s += f.three_d ? ", 3D" : ", 2D";
  s += f.double_precision ? ", double" : ", single precision";
  if (grid) s += f.iblank ? ", IBLANK" : ", no IBLANK";
  return s;
}

std::string g4(double v) {
  char text[32];
  std::snprintf(text, sizeof text, "%.4g", v);
  return text;
}

// Mean edge length of a 2D block: the thickness its one-cell extrusion gets.
double mean_edge(const Plot3DBlock& b) {
  double sum = 0;
  std::size_t n = 0;
  for (int j = 0; j < b.nj; ++j)
    for (int i = 0; i < b.ni; ++i) {
      const std::size_t m = std::size_t(i) + std::size_t(b.ni) * std::size_t(j);
      if (i + 1 < b.ni) sum += std::hypot(b.x[m + 1] - b.x[m], b.y[m + 1] - b.y[m]), ++n;
      if (j + 1 < b.nj) {
        const std::size_t u = m + std::size_t(b.ni);
        sum += std::hypot(b.x[u] - b.x[m], b.y[u] - b.y[m]), ++n;
      }
    }
  return n && sum > 0 ? sum / double(n) : 1.0;
}

}  // namespace

FieldFileContents read_plot3d_field(const std::string& path, const FieldOptions& options) {
  check_options(path, options, {"q", "format", "endian", "records", "blocks", "dims", "precision", "iblank"}, "PLOT3D");
  const Plot3DOverrides overrides = parse_plot3d_options(options);
  const auto q_option = options.find("q");
  if (q_option == options.end())
    throw UsageError(path + ": a PLOT3D grid holds no vectors; name its solution file with ?q=FILE");
  std::filesystem::path q_path = q_option->second;
  if (q_path.is_relative()) q_path = std::filesystem::path(path).parent_path() / q_path;
  if (!std::filesystem::exists(q_path)) throw InputError(q_path.string(), "", "no such file (the ?q= solution)");
  Plot3DData data = read_plot3d(path, q_path.string(), overrides);

  std::vector<CurvilinearBlock> blocks;
  for (const Plot3DBlock& p : data.blocks) {
    const bool flat = p.nk == 1;  // a 2D block: extruded one cell thick so it has volume
    const int layers = flat ? 2 : p.nk;
    const double thickness = flat ? mean_edge(p) : 0;
    CurvilinearBlock b;
    b.dims = {p.ni, p.nj, layers};
    const std::size_t plane = std::size_t(p.ni) * std::size_t(p.nj), n = b.dims.count();
    check_memory(path, "", double(n) * (3 * 8 + 6 * 4), "the curvilinear grid");
    b.xyz.resize(3 * n);
    b.vectors.resize(3 * n);
    b.scalars.assign(3, std::vector<float>(n));
    if (!p.iblank.empty()) b.iblank.resize(n);
    for (std::size_t m = 0; m < n; ++m) {
      const std::size_t s = flat ? m % plane : m;  // the source node
      b.xyz[3 * m] = p.x[s];
      b.xyz[3 * m + 1] = p.y[s];
      b.xyz[3 * m + 2] = flat ? (m < plane ? 0.0 : thickness) : p.z[s];
      if (!p.iblank.empty()) b.iblank[m] = p.iblank[s];
      const double rho = p.q[0][s], e = p.q[4][s];
      const double u = p.q[1][s] / rho, v = p.q[2][s] / rho, w = p.q[3][s] / rho;
      const bool ok = rho > 0 && std::isfinite(u) && std::isfinite(v) && std::isfinite(w);
      const double nan = std::numeric_limits<double>::quiet_NaN();
      const double speed2 = u * u + v * v + w * w;
      const double pressure = ok ? (gamma_air - 1) * (e - 0.5 * rho * speed2) : nan;
      const double mach = ok && pressure > 0 ? std::sqrt(speed2) / std::sqrt(gamma_air * pressure / rho) : nan;
      b.vectors[3 * m] = float(ok ? u : nan);
      b.vectors[3 * m + 1] = float(ok ? v : nan);
      b.vectors[3 * m + 2] = float(ok ? w : nan);
      b.scalars[0][m] = float(rho);
      b.scalars[1][m] = float(pressure);
      b.scalars[2][m] = float(mach);
    }
    blocks.push_back(std::move(b));
  }
  // PLOT3D's nondimensional solution has free-stream density and speed of sound 1,
  // so the free stream is Mach * (cos alpha, sin alpha, 0) with alpha in degrees,
  // in the x-y plane (x downstream, y up, as in seed 002's blunt fin).
  std::optional<Vec3> free_stream;
  const Plot3DBlock& first = data.blocks.front();
  if (first.mach > 0) {
    const double a = first.alpha * std::numbers::pi / 180.0;
    free_stream = Vec3{first.mach * std::cos(a), first.mach * std::sin(a), 0.0};
  }
  FieldFileContents out;
  try {
    out.field = std::make_unique<CurvilinearGrid>(std::move(blocks), std::vector<std::string>{"density", "pressure", "mach_number"},
                                                  free_stream);
  } catch (const UsageError& e) {
    throw InputError(path, "", e.what());
  }
  out.format = "PLOT3D grid (" + describe_format(data.grid_format, true) + ") + solution " + q_path.filename().string() +
               " (" + describe_format(data.q_format, false) + ")";
  out.arrays.push_back("x, y" + std::string(data.grid_format.three_d ? ", z" : "") + ": node coordinates" +
                       (data.grid_format.iblank ? " + IBLANK" : ""));
  out.arrays.push_back("density, momentum, energy: the solution; vectors = momentum / density (read)");
  out.arrays.push_back("header: Mach " + g4(first.mach) + ", alpha " + g4(first.alpha) + " deg, Re " +
                       g4(first.reynolds) + ", time " + g4(first.time));
  return out;
}

}  // namespace flowscene::io

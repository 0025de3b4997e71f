#include "volume/resampling_error.h"

#include <tbb/parallel_for.h>

#include <algorithm>
#include <cmath>
#include <limits>

namespace flowscene {

std::optional<double> lattice_value(const VoxelLattice& l, const std::vector<float>& values,
                                    const std::vector<unsigned char>& valid, Point3 p) {
  int base[3];
  double frac[3];
  const int n[3] = {l.nx, l.ny, l.nz};
  for (int a = 0; a < 3; ++a) {
    const double u = std::clamp((p[a] - l.origin[a]) / l.voxel, 0.0, double(n[a] - 1));
    base[a] = std::min(int(u), std::max(n[a] - 2, 0));
    frac[a] = n[a] > 1 ? u - base[a] : 0.0;
  }
  double v = 0;
  for (int c = 0; c < 8; ++c) {
    const int i = std::min(base[0] + (c & 1), n[0] - 1), j = std::min(base[1] + ((c >> 1) & 1), n[1] - 1),
              k = std::min(base[2] + ((c >> 2) & 1), n[2] - 1);
    const std::size_t m = l.index(i, j, k);
    if (!valid[m]) return std::nullopt;
    v += (c & 1 ? frac[0] : 1 - frac[0]) * (c & 2 ? frac[1] : 1 - frac[1]) * (c & 4 ? frac[2] : 1 - frac[2]) *
         double(values[m]);
  }
  return v;
}

ResamplingError measure_resampling_error(const CurvilinearGrid& grid, const VoxelLattice& lattice,
                                         const std::vector<float>& values, const std::vector<unsigned char>& valid,
                                         const std::function<std::optional<double>(Point3)>& exact,
                                         std::size_t max_points) {
  // The test points, in a fixed order: every stride-th cell centre.
  std::vector<Point3> points;
  const std::size_t cells = grid.cell_count(), stride = std::max<std::size_t>(1, cells / std::max<std::size_t>(max_points, 1));
  std::size_t n = 0;
  for (std::size_t b = 0; b < grid.blocks().size(); ++b) {
    const GridDims d = grid.blocks()[b].dims;
    for (int k = 0; k + 1 < d.nz; ++k)
      for (int j = 0; j + 1 < d.ny; ++j)
        for (int i = 0; i + 1 < d.nx; ++i, ++n)
          if (n % stride == 0) points.push_back(grid.position(int(b), i, j, k, 0.5, 0.5, 0.5));
  }
  std::vector<double> error(points.size(), std::numeric_limits<double>::quiet_NaN()), truth(points.size(), 0.0);
  tbb::parallel_for(std::size_t(0), points.size(), [&](std::size_t m) {
    const auto e = exact(points[m]);
    const auto r = lattice_value(lattice, values, valid, points[m]);
    if (e && r && std::isfinite(*e)) error[m] = std::fabs(*r - *e), truth[m] = *e;
  });
  // Summed in order after the parallel part: the same figures for any thread count.
  ResamplingError out;
  double sum2 = 0, lo = std::numeric_limits<double>::infinity(), hi = -lo;
  for (std::size_t m = 0; m < points.size(); ++m) {
    if (std::isnan(error[m])) continue;
    out.max_abs = std::max(out.max_abs, error[m]);
    sum2 += error[m] * error[m];
    lo = std::min(lo, truth[m]), hi = std::max(hi, truth[m]);
    ++out.points;
  }
  if (out.points > 0) out.rms = std::sqrt(sum2 / double(out.points)), out.value_range = hi - lo;
  return out;
}

}  // namespace flowscene

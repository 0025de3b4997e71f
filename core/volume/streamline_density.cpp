#include "volume/streamline_density.h"

#include "util/errors.h"

#include <tbb/parallel_for.h>

#include <algorithm>
#include <cmath>
#include <numbers>

namespace flowscene {

double wendland_c2(double d, double r) {
  const double q = d / r;
  if (q >= 1) return 0;
  const double a = 1 - q;
  return 21.0 / (2.0 * std::numbers::pi * r * r * r) * a * a * a * a * (1 + 4 * q);
}

namespace {

struct WeightedPoint {
  Point3 p;
  double length;  // world units of curve the point stands for
};

// Samples every curve at spacing <= `spacing`, each sample the midpoint of its
// piece and weighted by the piece's length.
std::vector<WeightedPoint> resample(const CurveSet& curves, double spacing) {
  std::vector<WeightedPoint> out;
  for (std::size_t c = 0; c < curves.curves(); ++c)
    for (std::size_t i = curves.begin(c); i + 1 < curves.end(c); ++i) {
      const Point3 a = curves.positions[i], b = curves.positions[i + 1];
      const double len = distance(a, b);
      if (!(len > 0)) continue;
      const int pieces = std::max(1, int(std::ceil(len / spacing)));
      for (int k = 0; k < pieces; ++k) out.push_back({a + (b - a) * ((k + 0.5) / pieces), len / pieces});
    }
  return out;
}

// Voxel index range [lo, hi] along one axis within distance r of coordinate c.
void reach(double c, double origin, double voxel, double r, int n, int& lo, int& hi) {
  lo = std::max(0, int(std::ceil((c - r - origin) / voxel)));
  hi = std::min(n - 1, int(std::floor((c + r - origin) / voxel)));
}

}  // namespace

std::vector<float> splat_streamlines(const CurveSet& curves, const VoxelLattice& l, double r, SplatMode mode) {
  if (!(r > 0) || !std::isfinite(r)) throw UsageError("streamline density: radius must be positive");
  std::vector<float> value(l.count(), 0.0f);
  const double h = l.voxel;
  if (mode == SplatMode::tube_occupancy) {
    // Per slab, the segments that reach it; each voxel takes the distance to them.
    tbb::parallel_for(0, l.nz, [&](int k) {
      const double z = l.origin.z + k * h;
      for (std::size_t c = 0; c < curves.curves(); ++c)
        for (std::size_t i = curves.begin(c); i < curves.end(c); ++i) {
          // Segments [i, i+1]; a curve of one point is one segment of length 0.
          if (i + 1 == curves.end(c) && i > curves.begin(c)) break;
          const Point3 a = curves.positions[i], b = curves.positions[std::min(i + 1, curves.end(c) - 1)];
          if (std::min(a.z, b.z) - r > z || std::max(a.z, b.z) + r < z) continue;
          int x0, x1, y0, y1;
          reach(0.5 * (a.x + b.x), l.origin.x, h, 0.5 * std::fabs(a.x - b.x) + r, l.nx, x0, x1);
          reach(0.5 * (a.y + b.y), l.origin.y, h, 0.5 * std::fabs(a.y - b.y) + r, l.ny, y0, y1);
          for (int j = y0; j <= y1; ++j)
            for (int ii = x0; ii <= x1; ++ii) {
              float& v = value[l.index(ii, j, k)];
              if (v == 0.0f && distance_to_segment(l.centre(ii, j, k), a, b) <= r) v = 1.0f;
            }
        }
    });
    return value;
  }
  // line_density: renormalized Wendland splats of resampled points.
  const auto points = resample(curves, std::min(0.25 * r, 0.5 * h));
  // Each point's kernel sum over the voxels it reaches (its renormalization).
  std::vector<double> norm(points.size(), 0.0);
  tbb::parallel_for(std::size_t(0), points.size(), [&](std::size_t n) {
    const Point3 p = points[n].p;
    int x0, x1, y0, y1, z0, z1;
    reach(p.x, l.origin.x, h, r, l.nx, x0, x1);
    reach(p.y, l.origin.y, h, r, l.ny, y0, y1);
    reach(p.z, l.origin.z, h, r, l.nz, z0, z1);
    double sum = 0;
    for (int k = z0; k <= z1; ++k)
      for (int j = y0; j <= y1; ++j)
        for (int i = x0; i <= x1; ++i) sum += wendland_c2(distance(l.centre(i, j, k), p), r);
    norm[n] = sum * h * h * h;
  });
  tbb::parallel_for(0, l.nz, [&](int k) {
    const double z = l.origin.z + k * h;
    for (std::size_t n = 0; n < points.size(); ++n) {
      const Point3 p = points[n].p;
      if (std::fabs(p.z - z) >= r || !(norm[n] > 0)) continue;
      const double w = points[n].length / norm[n];
      int x0, x1, y0, y1;
      reach(p.x, l.origin.x, h, r, l.nx, x0, x1);
      reach(p.y, l.origin.y, h, r, l.ny, y0, y1);
      for (int j = y0; j <= y1; ++j)
        for (int i = x0; i <= x1; ++i) {
          const double kv = wendland_c2(distance(l.centre(i, j, k), p), r);
          if (kv > 0) value[l.index(i, j, k)] += float(w * kv);
        }
    }
  });
  return value;
}

}  // namespace flowscene

#include "shape/contour_bands.h"

#include <algorithm>
#include <limits>

namespace flowscene {

namespace {
bool before(Point3 a, Point3 b) {
  if (a.x != b.x) return a.x < b.x;
  if (a.y != b.y) return a.y < b.y;
  return a.z < b.z;
}
}  // namespace

Point3 level_crossing(Point3 a, double fa, Point3 b, double fb, double c) {
  if (before(b, a)) std::swap(a, b), std::swap(fa, fb);
  const double s = (c - fa) / (fb - fa);
  return a + (b - a) * s;
}

std::vector<double> equal_band_levels(double lo, double hi, int n) {
  std::vector<double> levels;
  for (int k = 1; k < n; ++k) levels.push_back(lo + (hi - lo) * k / n);
  return levels;
}

void split_into_bands(const std::array<Point3, 3>& p, const std::array<double, 3>& f,
                      const std::vector<double>& levels, std::vector<BandPolygon>& out) {
  const double fmin = std::min({f[0], f[1], f[2]}), fmax = std::max({f[0], f[1], f[2]});
  // Band k holds values in [lo_k, hi_k]; the triangle touches bands first..last.
  const int first = int(std::lower_bound(levels.begin(), levels.end(), fmin) - levels.begin());
  const int last = int(std::upper_bound(levels.begin(), levels.end(), fmax) - levels.begin());
  constexpr double inf = std::numeric_limits<double>::infinity();
  for (int band = first; band <= last && band <= int(levels.size()); ++band) {
    const double lo = band == 0 ? -inf : levels[std::size_t(band) - 1];
    const double hi = band == int(levels.size()) ? inf : levels[std::size_t(band)];
    // Walk the triangle's boundary: keep the corners inside the slab and add the
    // points where an edge crosses lo or hi, in the order met along the edge.
    BandPolygon poly;
    poly.band = band;
    auto add = [&](Point3 q) {
      if (poly.count < 5) poly.corners[std::size_t(poly.count)] = q;
      ++poly.count;
    };
    for (int e = 0; e < 3; ++e) {
      const int a = e, b = (e + 1) % 3;
      if (f[a] >= lo && f[a] <= hi) add(p[a]);
      const double ends[2] = {lo, hi};
      const bool rising = f[a] < f[b];
      for (int k = 0; k < 2; ++k) {
        const double c = ends[rising ? k : 1 - k];
        if (std::min(f[a], f[b]) < c && c < std::max(f[a], f[b])) add(level_crossing(p[a], f[a], p[b], f[b], c));
      }
    }
    if (poly.count >= 3 && poly.count <= 5) out.push_back(poly);
  }
}

}  // namespace flowscene

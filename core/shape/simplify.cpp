#include "shape/simplify.h"

#include <algorithm>
#include <cmath>
#include <numbers>
#include <utility>

namespace flowscene {

double pixel_footprint(const CameraDesc& camera, int width, Point3 p) {
  if (camera.orthographic) return camera.ortho_width / width;
  const Vec3 forward = normalize(camera.look_at - camera.position);
  const double depth = std::max(dot(p - camera.position, forward), 1e-9);
  return 2.0 * depth * std::tan(camera.fov_deg * std::numbers::pi / 360.0) / width;
}

namespace {

// The splitting of Douglas & Peucker, on a stack of spans: worst(a, b) gives the
// point of (a, b) farthest off the chord a-b and its deviation as a fraction of
// what is allowed there; above 1, that point is kept and splits the span.
template <typename Worst>
std::vector<std::uint32_t> split_spans(std::size_t first, std::size_t last, Worst&& worst) {
  std::vector<std::uint32_t> kept;
  if (last <= first) return kept;
  if (last - first <= 2) {
    for (std::size_t i = first; i < last; ++i) kept.push_back(std::uint32_t(i));
    return kept;
  }
  std::vector<unsigned char> keep(last - first, 0);
  keep.front() = keep.back() = 1;
  std::vector<std::pair<std::size_t, std::size_t>> spans{{first, last - 1}};
  while (!spans.empty()) {
    auto [a, b] = spans.back();
    spans.pop_back();
    const auto [deviation, at] = worst(a, b);
    if (deviation > 1.0) {
      keep[at - first] = 1;
      spans.push_back({a, at});
      spans.push_back({at, b});
    }
  }
  for (std::size_t i = first; i < last; ++i)
    if (keep[i - first]) kept.push_back(std::uint32_t(i));
  return kept;
}

}  // namespace

std::vector<std::uint32_t> douglas_peucker(std::span<const Point3> pts, std::size_t first, std::size_t last,
                                           const std::function<double(Point3)>& tolerance) {
  return split_spans(first, last, [&](std::size_t a, std::size_t b) {
    double worst = 0;
    std::size_t at = a;
    for (std::size_t i = a + 1; i < b; ++i) {
      // Deviation relative to the point's own tolerance: the point that most
      // exceeds what its pixel allows splits the span.
      const double d = distance_to_segment(pts[i], pts[a], pts[b]) / std::max(tolerance(pts[i]), 1e-300);
      if (d > worst) worst = d, at = i;
    }
    return std::pair{worst, at};
  });
}

std::vector<std::uint32_t> douglas_peucker(std::span<const Point3> pts, std::size_t first, std::size_t last,
                                           double tolerance) {
  const double inv_tolerance2 = 1 / std::max(tolerance * tolerance, 1e-300);
  return split_spans(first, last, [&](std::size_t a, std::size_t b) {
    // One tolerance for all: the farthest point in squared distance, the chord's
    // terms taken once per span (no root, no division per point).
    const Point3 pa = pts[a];
    const Vec3 ab = pts[b] - pa;
    const double len2 = dot(ab, ab), inv_len2 = len2 > 0 ? 1 / len2 : 0.0;
    double worst = 0;
    std::size_t at = a;
    for (std::size_t i = a + 1; i < b; ++i) {
      const Vec3 ax = pts[i] - pa;
      const double t = std::clamp(dot(ax, ab) * inv_len2, 0.0, 1.0);
      const Vec3 off = ax - ab * t;
      const double d2 = dot(off, off);
      if (d2 > worst) worst = d2, at = i;
    }
    return std::pair{worst * inv_tolerance2, at};
  });
}

std::vector<std::uint32_t> simplify_for_image(const CurveSet& curves, const CameraDesc& camera, int width,
                                              double pixels, SimplifyReport& report) {
  std::vector<std::uint32_t> kept;
  report = {};
  report.points_before = curves.points();
  auto tolerance = [&](Point3 p) { return pixels * pixel_footprint(camera, width, p); };
  for (std::size_t c = 0; c < curves.curves(); ++c) {
    const auto k = douglas_peucker(curves.positions, curves.begin(c), curves.end(c), tolerance);
    // The achieved error: every dropped point against the kept segment around it.
    for (std::size_t s = 0; s + 1 < k.size(); ++s)
      for (std::uint32_t i = k[s] + 1; i < k[s + 1]; ++i) {
        const double d = distance_to_segment(curves.positions[i], curves.positions[k[s]], curves.positions[k[s + 1]]);
        report.max_error_world = std::max(report.max_error_world, d);
        report.max_error_pixels =
            std::max(report.max_error_pixels, d / pixel_footprint(camera, width, curves.positions[i]));
      }
    kept.insert(kept.end(), k.begin(), k.end());
  }
  report.points_after = kept.size();
  return kept;
}

}  // namespace flowscene

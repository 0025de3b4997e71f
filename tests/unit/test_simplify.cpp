// Curve simplification to the image: the error stays under the tolerance, in
// world units and in pixels, and no more points are kept than the curve needs.
#include "shape/simplify.h"

#include <gtest/gtest.h>

#include <cmath>
#include <numbers>

namespace flowscene {
namespace {

TEST(Simplify, StraightLineKeepsItsEnds) {
  std::vector<Point3> p;
  for (int i = 0; i <= 1000; ++i) p.push_back({i * 1e-3, 0.5, 0.5});
  const auto k = douglas_peucker(p, 0, p.size(), [](Point3) { return 1e-9; });
  ASSERT_EQ(k.size(), 2u);
  EXPECT_EQ(k.front(), 0u);
  EXPECT_EQ(k.back(), 1000u);
}

TEST(Simplify, CircleErrorStaysUnderTheTolerance) {
  // A circle of radius R in n points; a chord of angle a misses it by R(1 - cos(a/2)),
  // so tolerance tol needs about pi / acos(1 - tol/R) chords.
  const double R = 0.3, tol = 1e-4;
  CurveSet c;
  c.offsets = {0};
  for (int i = 0; i <= 4000; ++i) {
    const double a = 2 * std::numbers::pi * i / 4000;
    c.positions.push_back({0.5 + R * std::cos(a), 0.5 + R * std::sin(a), 0.5});
  }
  c.offsets.push_back(std::uint32_t(c.positions.size()));
  const auto k = douglas_peucker(c.positions, 0, c.points(), [&](Point3) { return tol; });
  double worst = 0;
  for (std::size_t s = 0; s + 1 < k.size(); ++s)
    for (std::uint32_t i = k[s] + 1; i < k[s + 1]; ++i) {
      const Point3 a = c.positions[k[s]], b = c.positions[k[s + 1]], x = c.positions[i];
      const Vec3 ab = b - a;
      const double t = std::clamp(dot(x - a, ab) / dot(ab, ab), 0.0, 1.0);
      worst = std::max(worst, distance(x, a + ab * t));
    }
  EXPECT_LE(worst, tol);
  const double needed = std::numbers::pi / std::acos(1 - tol / R);  // ~86 chords
  EXPECT_LT(double(k.size()), 2.5 * needed) << k.size();
  EXPECT_GT(double(k.size()), 0.9 * needed) << k.size();
}

TEST(Simplify, OneToleranceKeepsWhatTheToleranceFunctionKeeps) {
  // The constant-tolerance overload compares squared distances without a call
  // per point; on a helix with a wobble it keeps the same points.
  CurveSet c;
  c.offsets = {0};
  for (int i = 0; i <= 3000; ++i) {
    const double a = 8 * std::numbers::pi * i / 3000;
    const double r = 0.2 + 0.01 * std::sin(13 * a);
    c.positions.push_back({0.5 + r * std::cos(a), 0.5 + r * std::sin(a), 0.1 + 0.8 * i / 3000.0});
  }
  c.offsets.push_back(std::uint32_t(c.positions.size()));
  for (const double tol : {1e-5, 1e-4, 1e-3, 1e-2}) {
    const auto by_function = douglas_peucker(c.positions, 0, c.points(), [&](Point3) { return tol; });
    const auto by_value = douglas_peucker(c.positions, 0, c.points(), tol);
    EXPECT_EQ(by_value, by_function) << tol;
    EXPECT_GT(by_value.size(), 2u) << tol;
  }
  EXPECT_EQ(douglas_peucker(c.positions, 5, 6, 1e-3), std::vector<std::uint32_t>{5});
  EXPECT_TRUE(douglas_peucker(c.positions, 6, 6, 1e-3).empty());
}

TEST(Simplify, ForTheImageMeasuresItsErrorInPixels) {
  CameraDesc cam;  // from (2, -2, 1.5) towards (0.5, 0.5, 0.5), 40 degrees
  CurveSet c;
  c.offsets = {0};
  for (int i = 0; i <= 2000; ++i) {  // a helix through the view
    const double a = 6 * std::numbers::pi * i / 2000;
    c.positions.push_back({0.5 + 0.2 * std::cos(a), 0.5 + 0.2 * std::sin(a), 0.2 + 0.6 * i / 2000.0});
  }
  c.offsets.push_back(std::uint32_t(c.positions.size()));
  SimplifyReport r;
  const auto k = simplify_for_image(c, cam, 320, 0.25, r);
  EXPECT_EQ(r.points_before, 2001u);
  EXPECT_EQ(r.points_after, k.size());
  EXPECT_LT(r.points_after, r.points_before / 5);
  EXPECT_LE(r.max_error_pixels, 0.25);
  EXPECT_GT(r.max_error_pixels, 0.05);  // it does use the tolerance it is given
  // A pixel at distance d spans 2 d tan(fov/2) / width.
  const double d = dot(Point3{0.5, 0.5, 0.5} - cam.position, normalize(cam.look_at - cam.position));
  EXPECT_NEAR(pixel_footprint(cam, 320, {0.5, 0.5, 0.5}), 2 * d * std::tan(20 * std::numbers::pi / 180) / 320, 1e-12);
}

}  // namespace
}  // namespace flowscene

// Stream ribbons (shape/ribbon.h) against analytic twists: on the axis of a rigid
// rotation with axial flow, v = (-W0 (y - 1/2), W0 (x - 1/2), W), the streamline is
// straight, the streamwise vorticity 2 W0, so the ribbon turns by W0 L / W over a
// length L; in a potential vortex (no vorticity) a ribbon along a circular
// streamline does not turn against its rotation-minimizing frame.
#include "shape/ribbon.h"

#include "field/analytic_field.h"
#include "shape/thick_line.h"

#include <gtest/gtest.h>

#include <cmath>
#include <numbers>

namespace flowscene {
namespace {

CurveSet curve_through(const std::vector<Point3>& points, const Field& field) {
  CurveSet c;
  double s = 0;
  for (std::size_t i = 0; i < points.size(); ++i) {
    if (i) s += distance(points[i], points[i - 1]);
    c.positions.push_back(points[i]), c.arc_length.push_back(s), c.time.push_back(s);
    c.speed.push_back(length(field.sample(points[i]).v));
  }
  c.offsets.push_back(std::uint32_t(points.size()));
  c.seeds.push_back(points.front());
  c.termination.push_back(Termination::left_domain), c.termination_start.push_back(Termination::seed);
  return c;
}

TEST(StreamRibbon, TwistsByHalfTheStreamwiseVorticity) {
  const double w0 = 3.0, w = 2.0;
  AnalyticField field([&](Point3 p) { return Vec3{-w0 * (p.y - 0.5), w0 * (p.x - 0.5), w}; }, {{0, 0, 0}, {1, 1, 1}}, 0.01);
  std::vector<Point3> axis;
  for (int i = 0; i <= 80; ++i) axis.push_back({0.5, 0.5, 0.1 + 0.8 * i / 80.0});
  const CurveSet c = curve_through(axis, field);
  const std::vector<Rgb> colors(c.points(), Rgb{1, 0, 0});
  const Ribbons r = make_stream_ribbons(field, c, colors, {0.05, true});
  EXPECT_NEAR(r.angle.back(), w0 * 0.8 / w, 1e-9);
  // The last pair of vertices spans the first pair turned by that angle about z.
  const Vec3 first = r.mesh.positions[1] - r.mesh.positions[0];
  const Vec3 last = r.mesh.positions[2 * 80 + 1] - r.mesh.positions[2 * 80];
  EXPECT_NEAR(length(first), 0.05, 1e-12);
  EXPECT_NEAR(length(last), 0.05, 1e-12);
  const double turned = std::atan2(cross(first, last).z, dot(first, last));
  EXPECT_NEAR(turned, w0 * 0.8 / w, 1e-9);
  EXPECT_EQ(r.mesh.triangles.size(), 2u * 80);
  EXPECT_FALSE(r.mesh.face_colors);

  // Without twist the ribbon keeps its frame's direction.
  const Ribbons flat = make_stream_ribbons(field, c, colors, {0.05, false});
  EXPECT_EQ(flat.angle.back(), 0.0);
  const Vec3 flat_last = flat.mesh.positions[2 * 80 + 1] - flat.mesh.positions[2 * 80];
  EXPECT_NEAR(dot(normalize(first), normalize(flat_last)), 1.0, 1e-12);
}

TEST(StreamRibbon, PotentialVortexDoesNotTwist) {
  // v = e_theta / r about (0.5, 0.5): curl-free away from the axis.
  AnalyticField field(
      [](Point3 p) {
        const double x = p.x - 0.5, y = p.y - 0.5, r2 = x * x + y * y;
        return Vec3{-y / r2, x / r2, 0.0};
      },
      {{0, 0, 0}, {1, 1, 1}}, 0.01);
  std::vector<Point3> circle;
  for (int i = 0; i <= 200; ++i) {
    const double a = 1.5 * std::numbers::pi * i / 200;
    circle.push_back({0.5 + 0.3 * std::cos(a), 0.5 + 0.3 * std::sin(a), 0.5});
  }
  const CurveSet c = curve_through(circle, field);
  const Ribbons r = make_stream_ribbons(field, c, std::vector<Rgb>(c.points(), Rgb{1, 1, 1}), {0.02, true});
  // The velocity gradient comes from finite differences: the vorticity is zero to
  // their error, and so is the angle.
  EXPECT_NEAR(r.angle.back(), 0.0, 1e-4);
}

TEST(StreamRibbon, ShortCurvesMakeNothing) {
  AnalyticField field([](Point3) { return Vec3{1, 0, 0}; }, {{0, 0, 0}, {1, 1, 1}}, 0.01);
  const CurveSet c = curve_through({{0.5, 0.5, 0.5}}, field);
  const Ribbons r = make_stream_ribbons(field, c, {Rgb{1, 1, 1}}, {0.02, true});
  EXPECT_TRUE(r.mesh.positions.empty());
  EXPECT_TRUE(r.mesh.triangles.empty());
}

}  // namespace
}  // namespace flowscene

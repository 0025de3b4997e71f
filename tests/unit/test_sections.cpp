// Cross-sections, contour bands, arrows and glyph shapes (shape/section.h,
// shape/contour_bands.h) against analytic answers.
#include "field/analytic_field.h"
#include "render/color_bar.h"
#include "shape/contour_bands.h"
#include "shape/section.h"

#include <gtest/gtest.h>

#include <cmath>
#include <random>

namespace flowscene {
namespace {

double polygon_area(const BandPolygon& p) {
  Vec3 sum{0, 0, 0};
  for (int i = 0; i < p.count; ++i) sum = sum + cross(p.corners[i] - Point3{0, 0, 0}, p.corners[(i + 1) % p.count] - Point3{0, 0, 0});
  return 0.5 * length(sum);
}

// f = x on the triangle (0,0), (1,0), (0,1): the part with a <= x <= b has area
// integral_a^b (1 - x) dx = (b - a) - (b^2 - a^2) / 2.
TEST(ContourBands, BandAreasOfALinearFieldAreExact) {
  const std::array<Point3, 3> p{Point3{0, 0, 0}, Point3{1, 0, 0}, Point3{0, 1, 0}};
  const std::array<double, 3> f{0, 1, 0};
  const std::vector<double> levels{0.2, 0.5, 0.7};
  std::vector<BandPolygon> bands;
  split_into_bands(p, f, levels, bands);
  ASSERT_EQ(bands.size(), 4u);
  const double edges[5] = {0, 0.2, 0.5, 0.7, 1};
  for (const BandPolygon& b : bands) {
    const double lo = edges[b.band], hi = edges[b.band + 1];
    EXPECT_NEAR(polygon_area(b), (hi - lo) - (hi * hi - lo * lo) / 2, 1e-14) << "band " << b.band;
  }
}

// Random triangles and levels: band polygons have 3 to 5 corners, every corner's
// value lies in its band, and the bands tile the triangle.
TEST(ContourBands, PolygonsHaveAtMostFiveCornersAndTileTheTriangle) {
  std::mt19937_64 rng(7);
  std::uniform_real_distribution<double> u(-1, 1);
  const Vec3 g{0.3, 0.8, -0.2};  // f = g . p + 0.1, linear
  auto f_at = [&](Point3 q) { return dot(g, q - Point3{0, 0, 0}) + 0.1; };
  for (int trial = 0; trial < 2000; ++trial) {
    std::array<Point3, 3> p;
    std::array<double, 3> f;
    for (int k = 0; k < 3; ++k) p[k] = {u(rng), u(rng), u(rng)}, f[k] = f_at(p[k]);
    std::vector<double> levels;
    for (double c = -1.0 + 0.37 * u(rng); c < 1.0; c += 0.05 + 0.3 * std::abs(u(rng))) levels.push_back(c);
    std::vector<BandPolygon> bands;
    split_into_bands(p, f, levels, bands);
    double sum = 0;
    for (const BandPolygon& b : bands) {
      ASSERT_GE(b.count, 3);
      ASSERT_LE(b.count, 5);
      const double lo = b.band == 0 ? -1e300 : levels[b.band - 1];
      const double hi = b.band == int(levels.size()) ? 1e300 : levels[b.band];
      for (int i = 0; i < b.count; ++i) {
        const double v = f_at(b.corners[i]);
        EXPECT_GE(v, lo - 1e-12);
        EXPECT_LE(v, hi + 1e-12);
      }
      sum += polygon_area(b);
    }
    const double area = 0.5 * length(cross(p[1] - p[0], p[2] - p[0]));
    EXPECT_NEAR(sum, area, 1e-12 * std::max(1.0, area));
  }
}

AnalyticField uniform_flow(Vec3 v) {
  return AnalyticField([v](Point3) { return v; }, {{0, 0, 0}, {1, 1, 1}}, 1.0 / 32);
}

// A section of f = speed of v(p) = (x, 0, 0) (speed = x) normal to z: the bands
// cover the square exactly, no cracks between bands or triangles (the band
// corners are computed from the same edge ends), and band k's area is its width.
TEST(Sections, BandedSectionTilesTheSquareAndBandAreasMatch) {
  AnalyticField field([](Point3 p) { return Vec3{p.x, 0, 0}; }, {{0, 0, 0}, {1, 1, 1}}, 1.0 / 32);
  const SectionGrid grid = sample_section(field, Quantity::speed, axis_plane(field.bounds(), 2, 0.5), 32);
  ASSERT_EQ(grid.nu, 33);
  ASSERT_EQ(grid.nv, 33);
  const std::vector<double> levels = equal_band_levels(0, 1, 5);
  std::vector<Rgb> colors;
  for (int b = 0; b < 5; ++b) colors.push_back({double(b), 0, 0});
  const TriangleMesh mesh = banded_section_mesh(grid, levels, colors);
  EXPECT_NEAR(mesh.area(), 1.0, 1e-12);
  double band_area[5] = {};
  for (std::size_t t = 0; t < mesh.triangles.size(); ++t) {
    const auto& tri = mesh.triangles[t];
    band_area[int(mesh.colors[t][0])] +=
        0.5 * length(cross(mesh.positions[tri[1]] - mesh.positions[tri[0]], mesh.positions[tri[2]] - mesh.positions[tri[0]]));
  }
  for (int b = 0; b < 5; ++b) EXPECT_NEAR(band_area[b], 0.2, 1e-12) << "band " << b;
}

// Contour lines of speed = x lie on x = c exactly and form one line per level.
TEST(Sections, ContourLinesOfALinearFieldAreStraight) {
  AnalyticField field([](Point3 p) { return Vec3{p.x, 0, 0}; }, {{0, 0, 0}, {1, 1, 1}}, 1.0 / 32);
  const SectionGrid grid = sample_section(field, Quantity::speed, axis_plane(field.bounds(), 2, 0.5), 20);
  const std::vector<double> levels{0.33, 0.61};
  const CurveSet lines = contour_lines(grid, levels);
  ASSERT_EQ(lines.curves(), 2u);
  for (std::size_t c = 0; c < lines.curves(); ++c) {
    const double level = levels[c];
    // One point per lattice row and one per quad diagonal between them.
    EXPECT_EQ(lines.end(c) - lines.begin(c), std::size_t(2 * grid.nv - 1));
    for (std::size_t i = lines.begin(c); i < lines.end(c); ++i) EXPECT_NEAR(lines.positions[i].x, level, 1e-12);
  }
}

// A NaN hole in the field leaves a hole in the section, not a NaN vertex.
TEST(Sections, NanHolesAreLeftOut) {
  AnalyticField field(
      [](Point3 p) {
        return distance(p, Point3{0.5, 0.5, 0.5}) < 0.2 ? Vec3{NAN, NAN, NAN} : Vec3{p.x, p.y, 0};
      },
      {{0, 0, 0}, {1, 1, 1}}, 1.0 / 32);
  const SectionGrid grid = sample_section(field, Quantity::speed, axis_plane(field.bounds(), 2, 0.5), 32);
  const TriangleMesh mesh = banded_section_mesh(grid, equal_band_levels(0, 1.5, 6), std::vector<Rgb>(6, Rgb{1, 1, 1}));
  for (const Point3& q : mesh.positions) ASSERT_TRUE(std::isfinite(q.x) && std::isfinite(q.y) && std::isfinite(q.z));
  const double hole = M_PI * 0.2 * 0.2;
  EXPECT_LT(mesh.area(), 1.0 - 0.8 * hole);
  EXPECT_GT(mesh.area(), 1.0 - 1.6 * hole);
}

// The plane x + y + z = 1.5 cuts the unit cube in a regular hexagon of side
// sqrt(2)/2: area 3 sqrt(3) / 4.
TEST(Sections, OblicPlaneCutsTheCubeInAHexagon) {
  const SectionPlane plane{{0.5, 0.5, 0.5}, normalize(Vec3{1, 1, 1})};
  const auto poly = plane_box_polygon(plane, {{0, 0, 0}, {1, 1, 1}});
  ASSERT_EQ(poly.size(), 6u);
  Vec3 sum{0, 0, 0};
  for (std::size_t i = 0; i < poly.size(); ++i)
    sum = sum + cross(poly[i] - Point3{0, 0, 0}, poly[(i + 1) % poly.size()] - Point3{0, 0, 0});
  EXPECT_NEAR(0.5 * length(sum), 3 * std::sqrt(3.0) / 4, 1e-12);
  EXPECT_GT(dot(sum, plane.normal), 0);  // counter-clockwise about the normal
  for (const Point3& q : poly) EXPECT_NEAR(q.x + q.y + q.z, 1.5, 1e-12);
}

// Arrows of a uniform field: all parallel and equal, one per cell of the plot.
TEST(Arrows, UniformFieldGivesParallelEqualArrows) {
  const AnalyticField field = uniform_flow({1, 2, 0.5});
  const GlyphInstances g = section_arrows(field, axis_plane(field.bounds(), 1, 0.4), {5, 3, 0, 0},
                                          [](double, double) { return Rgb{1, 1, 1}; });
  ASSERT_EQ(g.size(), 15u);
  const Vec3 expected = normalize(Vec3{1, 2, 0.5}) * (0.9 * (1.0 / 5));  // the longest fills 0.9 of the narrower cell side
  for (std::size_t i = 0; i < g.size(); ++i) {
    EXPECT_NEAR(length(g.vector[i] - expected), 0.0, 1e-12);
    EXPECT_NEAR(g.position[i].y, 0.4, 1e-15);
  }
  // A cap shortens every arrow to it, the direction unchanged.
  const GlyphInstances capped = section_arrows(field, axis_plane(field.bounds(), 1, 0.4), {5, 3, 1.0, 0.05},
                                               [](double, double) { return Rgb{1, 1, 1}; });
  for (const Vec3& v : capped.vector) EXPECT_NEAR(length(v - normalize(Vec3{1, 2, 0.5}) * 0.05), 0.0, 1e-12);
}

// Cones along a straight curve: every `spacing`, pointing along it, centred on it.
TEST(Arrows, ConesAlongACurveAreEvenlySpaced) {
  CurveSet c;
  for (int i = 0; i <= 10; ++i) {
    c.positions.push_back({0.1 * i, 0, 0});
    c.arc_length.push_back(0.1 * i), c.speed.push_back(1), c.time.push_back(0);
  }
  c.offsets.push_back(11);
  const GlyphInstances g = arrows_along_curves(c, std::vector<Rgb>(11, Rgb{1, 0, 0}), 0.25, 0.02);
  ASSERT_EQ(g.size(), 4u);  // at 0.125, 0.375, 0.625, 0.875
  for (std::size_t i = 0; i < g.size(); ++i) {
    EXPECT_NEAR(g.position[i].x + 0.01, 0.125 + 0.25 * double(i), 1e-12);
    EXPECT_NEAR(length(g.vector[i] - Vec3{0.02, 0, 0}), 0.0, 1e-15);
  }
}

// The arrow shape encloses the volume of its polygonal shaft and head (signed
// volume by the divergence theorem: closed and consistently wound).
TEST(Glyphs, ArrowShapeIsClosedWithTheExpectedVolume) {
  const int sides = 16;
  const double r = 0.035, h = 0.3, R = 0.1;
  const TriangleMesh m = arrow_shape(sides, r, h, R);
  double volume = 0;
  for (const auto& t : m.triangles)
    volume += dot(m.positions[t[0]] - Point3{0, 0, 0},
                  cross(m.positions[t[1]] - Point3{0, 0, 0}, m.positions[t[2]] - Point3{0, 0, 0})) / 6;
  const double polygon = 0.5 * sides * std::sin(2 * M_PI / sides);  // area of the unit-radius polygon
  EXPECT_NEAR(volume, polygon * (r * r * (1 - h) + R * R * h / 3), 1e-12);
}

TEST(Glyphs, FrameAroundIsOrthonormalAndRightHanded) {
  for (Vec3 a : {Vec3{0, 0, 1}, Vec3{0, 0, -1}, normalize(Vec3{1, -2, 0.3}), Vec3{1, 0, 0}}) {
    Vec3 e1, e2;
    frame_around(a, e1, e2);
    EXPECT_NEAR(dot(e1, e2), 0, 1e-15);
    EXPECT_NEAR(length(e1), 1, 1e-15);
    EXPECT_NEAR(length(cross(e1, e2) - a), 0, 1e-15);
  }
}

TEST(ColorBar, TicksAreRoundNumbersInsideTheRange) {
  const auto a = nice_ticks(0, 0.27);  // step 0.05
  ASSERT_EQ(a.size(), 6u);
  for (std::size_t i = 0; i < a.size(); ++i) EXPECT_NEAR(a[i], 0.05 * double(i), 1e-15);
  const auto t = nice_ticks(-3.2, 7.9);  // step 2
  ASSERT_EQ(t.size(), 5u);
  EXPECT_DOUBLE_EQ(t.front(), -2);
  EXPECT_DOUBLE_EQ(t.back(), 6);
  // A range whose fifth rounds to zero (it counted ticks of step 0 until memory ran out).
  const auto tiny = nice_ticks(0, 5e-324);
  ASSERT_EQ(tiny.size(), 2u);
  EXPECT_EQ(tiny.back(), 5e-324);
}

// Large and tiny ranges factor out a power of ten, so labels stay short and fit: no
// ink may reach the bar image's right edge (a clipped label would).
TEST(ColorBar, LargeRangesShowMantissasAndFit) {
  EXPECT_EQ(color_bar_exponent(-1.4e6, 1.4e6), 6);
  EXPECT_EQ(color_bar_exponent(0, 3e-5), -5);
  EXPECT_EQ(color_bar_exponent(0, 0.27), 0);
  EXPECT_EQ(color_bar_exponent(0, 9999), 0);
  EXPECT_EQ(color_bar_exponent(-12000, 0), 4);
  for (double hi : {1.4e6, 123.456, 0.5}) {
    ColorBarSpec spec;
    spec.title = "helicity";
    spec.lo = -hi, spec.hi = hi;
    spec.color_of = [](double) { return Rgb{0.5, 0.5, 0.5}; };
    const Image bar = make_color_bar(spec, 56, 180);
    float edge = 0, inked = 0;
    for (int y = 0; y < bar.height; ++y) {
      edge = std::max(edge, bar.pixel(bar.width - 1, y)[3]);
      for (int x = bar.width / 2; x < bar.width; ++x) inked = std::max(inked, bar.pixel(x, y)[3]);
    }
    EXPECT_EQ(edge, 0.0f) << "range +-" << hi;
    EXPECT_GT(inked, 0.5f) << "labels drawn, range +-" << hi;
  }
}

}  // namespace
}  // namespace flowscene

// Trilinear interpolation on a uniform grid.
#include "field/uniform_grid.h"

#include <gtest/gtest.h>

#include <cmath>
#include <limits>

namespace flowscene {
namespace {

// Any field linear in x, y and z (and their products) is reproduced exactly by
// trilinear interpolation; this one mixes all three axes.
Vec3 linear_field(Point3 p) { return {1 + 2 * p.x - p.y + 0.5 * p.z, -3 * p.z + p.x * 0.25, 0.1 + p.y}; }

UniformGrid make_linear_grid(GridDims dims, Point3 origin, Vec3 h) {
  UniformGrid g(dims, origin, h);
  for (int k = 0; k < dims.nz; ++k)
    for (int j = 0; j < dims.ny; ++j)
      for (int i = 0; i < dims.nx; ++i) {
        Vec3 v = linear_field(g.node_position(i, j, k));
        g.set_node(i, j, k, {float(v.x), float(v.y), float(v.z)});
      }
  return g;
}

TEST(UniformGrid, ExactOnLinearFields) {
  // Spacings and origin are binary fractions so node values are exact in float.
  UniformGrid g = make_linear_grid({5, 4, 3}, {-1, 0.5, 2}, {0.25, 0.5, 0.125});
  for (double x = -1; x <= 0.0; x += 0.0625)
    for (double y = 0.5; y <= 2.0; y += 0.1875)
      for (double z = 2; z <= 2.25; z += 0.03125) {
        Sample s = g.sample({x, y, z});
        ASSERT_EQ(s.status, SampleStatus::ok);
        Vec3 e = linear_field({x, y, z});
        EXPECT_NEAR(s.v.x, e.x, 1e-6);
        EXPECT_NEAR(s.v.y, e.y, 1e-6);
        EXPECT_NEAR(s.v.z, e.z, 1e-6);
      }
}

TEST(UniformGrid, ReproducesNodesAndBounds) {
  UniformGrid g = make_linear_grid({3, 3, 3}, {0, 0, 0}, {0.5, 0.5, 0.5});
  Bounds3 b = g.bounds();
  EXPECT_DOUBLE_EQ(b.max.x, 1.0);
  Sample corner = g.sample({1.0, 1.0, 1.0});
  ASSERT_EQ(corner.status, SampleStatus::ok);
  EXPECT_NEAR(corner.v.x, linear_field({1, 1, 1}).x, 1e-6);
}

TEST(UniformGrid, OutsideAndNaN) {
  UniformGrid g = make_linear_grid({3, 3, 3}, {0, 0, 0}, {0.5, 0.5, 0.5});
  EXPECT_EQ(g.sample({1.0000001, 0.5, 0.5}).status, SampleStatus::outside);
  EXPECT_EQ(g.sample({-1e-9, 0.5, 0.5}).status, SampleStatus::outside);
  EXPECT_EQ(g.sample({std::nan(""), 0.5, 0.5}).status, SampleStatus::outside);
  g.set_node(1, 1, 1, {std::numeric_limits<float>::quiet_NaN(), 0, 0});
  EXPECT_EQ(g.sample({0.6, 0.6, 0.6}).status, SampleStatus::invalid);
  // A NaN node with zero weight does not poison its neighbours' cells.
  EXPECT_EQ(g.sample({0.0, 0.0, 0.0}).status, SampleStatus::ok);
}

TEST(UniformGrid, OneNodeThickAxis) {
  UniformGrid g = make_linear_grid({4, 4, 1}, {0, 0, 0}, {0.25, 0.25, 1});
  Sample s = g.sample({0.3, 0.4, 0.0});
  ASSERT_EQ(s.status, SampleStatus::ok);
  EXPECT_NEAR(s.v.x, linear_field({0.3, 0.4, 0}).x, 1e-6);
  EXPECT_EQ(g.sample({0.3, 0.4, 0.01}).status, SampleStatus::outside);
}

}  // namespace
}  // namespace flowscene

// Streamline density volumes: length is conserved, a straight line's cross
// section integrates to one, occupancy is exactly the tube, and threads do not
// change a byte.
#include "volume/streamline_density.h"

#include <gtest/gtest.h>
#include <tbb/global_control.h>

#include <cmath>
#include <numbers>

namespace flowscene {
namespace {

CurveSet line_and_helix() {
  CurveSet c;
  c.offsets = {0};
  for (int i = 0; i <= 100; ++i) c.positions.push_back({0.2 + 0.6 * i / 100.0, 0.5, 0.5});  // straight, length 0.6
  c.offsets.push_back(std::uint32_t(c.positions.size()));
  for (int i = 0; i <= 400; ++i) {  // a helix of radius 0.15 about (0.5, 0.5), rising 0.4 over two turns
    const double a = 4 * std::numbers::pi * i / 400.0;
    c.positions.push_back({0.5 + 0.15 * std::cos(a), 0.5 + 0.15 * std::sin(a), 0.3 + 0.4 * i / 400.0});
  }
  c.offsets.push_back(std::uint32_t(c.positions.size()));
  return c;
}

double polyline_length(const CurveSet& c) {
  double len = 0;
  for (std::size_t k = 0; k < c.curves(); ++k)
    for (std::size_t i = c.begin(k); i + 1 < c.end(k); ++i) len += distance(c.positions[i], c.positions[i + 1]);
  return len;
}

VoxelLattice unit_lattice(int n) { return VoxelLattice::covering({{0, 0, 0}, {1, 1, 1}}, 1.0 / n, "test", 0); }

TEST(StreamlineDensity, WendlandKernelIntegratesToOne) {
  // Radial integral 4 pi \int_0^r K(d) d^2 dd by the midpoint rule.
  const double r = 0.3;
  double sum = 0;
  const int n = 20000;
  for (int i = 0; i < n; ++i) {
    const double d = (i + 0.5) * r / n;
    sum += 4 * std::numbers::pi * wendland_c2(d, r) * d * d * r / n;
  }
  EXPECT_NEAR(sum, 1.0, 1e-8);
  EXPECT_EQ(wendland_c2(r, r), 0.0);
}

TEST(StreamlineDensity, LineDensityConservesLength) {
  const CurveSet c = line_and_helix();
  const VoxelLattice l = unit_lattice(48);
  const auto v = splat_streamlines(c, l, 0.05, SplatMode::line_density);
  double integral = 0;
  for (float x : v) integral += double(x) * l.voxel * l.voxel * l.voxel;
  // Renormalized splats: exact up to float summation (1e-5 relative).
  EXPECT_NEAR(integral / polyline_length(c), 1.0, 1e-5);
}

TEST(StreamlineDensity, StraightLineCrossSectionIntegratesToOne) {
  CurveSet c;
  c.offsets = {0};
  for (int i = 0; i <= 50; ++i) c.positions.push_back({0.1 + 0.8 * i / 50.0, 0.51, 0.47});
  c.offsets.push_back(std::uint32_t(c.positions.size()));
  const VoxelLattice l = unit_lattice(64);
  const auto v = splat_streamlines(c, l, 0.06, SplatMode::line_density);
  // Length per unit volume over a cross-section far from the ends: length per
  // length, 1 (the discrete kernel sum makes it exact to a few 1e-3).
  const int i = l.nx / 2;
  double section = 0;
  for (int k = 0; k < l.nz; ++k)
    for (int j = 0; j < l.ny; ++j) section += v[l.index(i, j, k)] * l.voxel * l.voxel;
  EXPECT_NEAR(section, 1.0, 5e-3);
}

TEST(StreamlineDensity, OccupancyIsExactlyTheTube) {
  CurveSet c;
  c.offsets = {0, 2};
  c.positions = {{0.2, 0.5, 0.5}, {0.8, 0.5, 0.5}};
  const VoxelLattice l = unit_lattice(40);
  const double r = 0.07;
  const auto v = splat_streamlines(c, l, r, SplatMode::tube_occupancy);
  long long inside = 0;
  for (int k = 0; k < l.nz; ++k)
    for (int j = 0; j < l.ny; ++j)
      for (int i = 0; i < l.nx; ++i) {
        const Point3 p = l.centre(i, j, k);
        const double x = std::clamp(p.x, 0.2, 0.8);
        const double d = std::hypot(p.x - x, std::hypot(p.y - 0.5, p.z - 0.5));
        ASSERT_EQ(v[l.index(i, j, k)], d <= r ? 1.0f : 0.0f) << i << " " << j << " " << k;
        inside += d <= r;
      }
  // The tube's volume, a cylinder plus two half-ball caps, in voxels (683).
  const double volume = std::numbers::pi * r * r * 0.6 + 4.0 / 3.0 * std::numbers::pi * r * r * r;
  EXPECT_NEAR(double(inside), volume / std::pow(l.voxel, 3), 0.1 * volume / std::pow(l.voxel, 3));
}

TEST(StreamlineDensity, SameBytesForAnyThreadCount) {
  const CurveSet c = line_and_helix();
  const VoxelLattice l = unit_lattice(40);
  std::vector<float> one, two;
  {
    tbb::global_control limit(tbb::global_control::max_allowed_parallelism, 1);
    one = splat_streamlines(c, l, 0.05, SplatMode::line_density);
  }
  {
    tbb::global_control limit(tbb::global_control::max_allowed_parallelism, 2);
    two = splat_streamlines(c, l, 0.05, SplatMode::line_density);
  }
  EXPECT_EQ(one, two);
}

}  // namespace
}  // namespace flowscene

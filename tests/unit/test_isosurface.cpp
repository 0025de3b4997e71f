// Isosurfaces (the reference's isosurface mode, seed 000) against analytic answers:
// the banded grid keeps the dense lattice's trilinear surface exactly; on a linear
// field (which trilinear interpolation reproduces) the first hit and the normal
// are exact to the bisection's resolution; on a sphere's field the hit lies on the
// sphere within the interpolation error; a ray from inside finds its way out; and
// skipping blocks finds the same hits as a brute-force fine march.
#include "render/isosurface_render.h"
#include "volume/isosurface_volume.h"

#include "io/vdb_writer.h"
#include "temp_dir_test.h"
#include "util/errors.h"

#include <gtest/gtest.h>

#include <cmath>
#include <functional>
#include <optional>
#include <random>
#include <utility>

namespace flowscene {
namespace {

class IsosurfaceTest : public testing::TempDirTest {
 protected:
  // The unit cube's n^3 lattice with values value(centre).
  IsosurfaceGrid grid_of(int n, const std::function<double(Point3)>& value, double level) {
    lattice_ = VoxelLattice::covering({{0, 0, 0}, {1, 1, 1}}, 1.0 / n, "test", 0);
    dense_.assign(lattice_.count(), 0.0f);
    std::vector<unsigned char> valid(lattice_.count(), 1);
    for (int k = 0; k < n; ++k)
      for (int j = 0; j < n; ++j)
        for (int i = 0; i < n; ++i) dense_[lattice_.index(i, j, k)] = float(value(lattice_.centre(i, j, k)));
    return make_isosurface_grid(lattice_, dense_, valid, level, "iso");
  }
  IsosurfaceMarcher marcher_of(const IsosurfaceGrid& g) {
    write_vdb(dir_ / "iso.vdb", {g.grid});
    IsosurfaceDesc d;
    d.name = d.grid = "iso";
    d.file = "iso.vdb";
    d.level = g.level;
    return IsosurfaceMarcher(dir_, d);
  }
  // The dense lattice's trilinear value (clamped to the lattice) at world p.
  double dense_at(Point3 p) const {
    const double x = (p.x - lattice_.origin.x) / lattice_.voxel, y = (p.y - lattice_.origin.y) / lattice_.voxel,
                 z = (p.z - lattice_.origin.z) / lattice_.voxel;
    auto v = [&](int i, int j, int k) {
      i = std::clamp(i, 0, lattice_.nx - 1), j = std::clamp(j, 0, lattice_.ny - 1), k = std::clamp(k, 0, lattice_.nz - 1);
      return double(dense_[lattice_.index(i, j, k)]);
    };
    return DenseVolume::trilinear(x, y, z, v);
  }
  VoxelLattice lattice_;
  std::vector<float> dense_;
};

TEST_F(IsosurfaceTest, BandedGridKeepsTheDenseSurfaceExactly) {
  // Two blobs: the band must hold every corner of every cell the surface crosses.
  auto blobs = [](Point3 p) {
    return std::exp(-40 * (std::pow(p.x - 0.3, 2) + std::pow(p.y - 0.4, 2) + std::pow(p.z - 0.5, 2))) +
           std::exp(-60 * (std::pow(p.x - 0.7, 2) + std::pow(p.y - 0.6, 2) + std::pow(p.z - 0.4, 2)));
  };
  const IsosurfaceGrid g = grid_of(32, blobs, 0.5);
  EXPECT_LT(g.grid->background(), 0.5f);
  EXPECT_GT(g.inside_voxels, 0);
  EXPECT_LT(g.stored_voxels, (long long)lattice_.count() / 4);  // a band, not the whole lattice
  const IsosurfaceMarcher m = marcher_of(g);
  std::mt19937 rng(3);
  std::uniform_real_distribution<double> u(lattice_.origin.x, 1 - lattice_.origin.x);
  int crossing_cells = 0;
  for (int s = 0; s < 20000; ++s) {
    const Point3 p{u(rng), u(rng), u(rng)};
    const double dense = dense_at(p) - 0.5, sparse = m.level_offset(p);
    EXPECT_EQ(dense < 0, sparse < 0) << "at " << p.x << " " << p.y << " " << p.z;
    if (sparse >= 0 || std::fabs(dense) < 0.05) {  // in or near the inside: the values themselves agree
      EXPECT_NEAR(sparse, dense, 1e-6);
      ++crossing_cells;
    }
  }
  EXPECT_GT(crossing_cells, 100);
}

TEST_F(IsosurfaceTest, LinearFieldHitAndNormalAreExact) {
  // f = 2x + y - 0.5 z: trilinear interpolation reproduces it, so the surface is
  // the plane 2x + y - 0.5z = level and its normal -(2, 1, -0.5)/|.|.
  const double level = 1.1;
  const IsosurfaceGrid g = grid_of(24, [](Point3 p) { return 2 * p.x + p.y - 0.5 * p.z; }, level);
  const IsosurfaceMarcher m = marcher_of(g);
  const Vec3 a{2, 1, -0.5};
  std::mt19937 rng(5);
  std::uniform_real_distribution<double> u(0.2, 0.8);
  for (int s = 0; s < 200; ++s) {
    const Point3 o{-1.0, u(rng), u(rng)};
    const Vec3 d = normalize(Vec3{1.0, u(rng) - 0.5, u(rng) - 0.5});
    const auto hit = m.first_hit(o, d, 0, 10);
    // Where the ray meets the plane, if inside the lattice's interior.
    const double t = (level - dot(a, o - Point3{0, 0, 0})) / dot(a, d);
    const Point3 p = o + d * t;
    const double margin = 1.5 / 24;
    if (p.x < margin || p.x > 1 - margin || p.y < margin || p.y > 1 - margin || p.z < margin || p.z > 1 - margin) continue;
    ASSERT_TRUE(hit.has_value());
    EXPECT_NEAR(hit->t, t, 1e-6);
    EXPECT_NEAR(dot(hit->normal, -normalize(a)), 1.0, 1e-9);
  }
}

TEST_F(IsosurfaceTest, SphereHitsLieOnTheSphere) {
  // f = 1 - |p - c| / 0.3: the surface at f = 0 is the sphere of radius 0.3.
  const Point3 c{0.5, 0.5, 0.5};
  const IsosurfaceGrid g = grid_of(64, [&](Point3 p) { return 1.0 - distance(p, c) / 0.3; }, 0.0);
  const IsosurfaceMarcher m = marcher_of(g);
  std::mt19937 rng(7);
  std::normal_distribution<double> gauss;
  double worst = 0, worst_angle = 0;
  for (int s = 0; s < 500; ++s) {
    const Vec3 d = normalize(Vec3{gauss(rng), gauss(rng), gauss(rng)});
    const Point3 o = c - d * 2.0;  // aimed at the centre
    const auto hit = m.first_hit(o, d, 0, 10);
    ASSERT_TRUE(hit.has_value());
    const Point3 p = o + d * hit->t;
    worst = std::max(worst, std::fabs(distance(p, c) - 0.3));
    worst_angle = std::max(worst_angle, std::acos(std::clamp(dot(hit->normal, normalize(p - c)), -1.0, 1.0)));
  }
  // Trilinear interpolation of |p - c| errs by O(h^2 / r): about 1e-4 here.
  EXPECT_LT(worst, 0.05 / 64);
  EXPECT_LT(worst_angle, 0.01);  // radians, from central differences one voxel apart
}

TEST_F(IsosurfaceTest, RayFromInsideFindsTheWayOut) {
  const Point3 c{0.5, 0.5, 0.5};
  const IsosurfaceGrid g = grid_of(48, [&](Point3 p) { return 1.0 - distance(p, c) / 0.3; }, 0.0);
  const IsosurfaceMarcher m = marcher_of(g);
  const auto hit = m.first_hit(c, normalize(Vec3{1, 2, 3}), 0, 10);
  ASSERT_TRUE(hit.has_value());
  EXPECT_NEAR(hit->t, 0.3, 0.05 / 48);
  // Nothing beyond the sphere: a ray leaving it after the exit finds nothing more.
  EXPECT_FALSE(m.first_hit(c, normalize(Vec3{1, 2, 3}), hit->t + 1e-3, 10).has_value());
}

// The first inside chord [in, out] along o + t d, by brute force: the level offset
// every `step` for t in [from, to), no skipping; o's side counts as the start.
std::pair<std::optional<double>, std::optional<double>> first_chord(const IsosurfaceMarcher& m, Point3 o, Vec3 d,
                                                                    double from, double to, double step) {
  std::optional<double> in, out;
  double prev = m.level_offset(o);
  for (double t = from; t < to && !out; t += step) {
    const double f = m.level_offset(o + d * t);
    if ((f < 0) != (prev < 0)) (in ? out : in) = t;
    prev = f;
  }
  return {in, out};
}

TEST_F(IsosurfaceTest, BlockSkippingFindsTheSameHitsAsAFineMarch) {
  // Small blobs in a large empty lattice: most blocks are skipped.
  auto blobs = [](Point3 p) {
    return std::exp(-400 * (std::pow(p.x - 0.2, 2) + std::pow(p.y - 0.7, 2) + std::pow(p.z - 0.3, 2))) +
           std::exp(-300 * (std::pow(p.x - 0.8, 2) + std::pow(p.y - 0.3, 2) + std::pow(p.z - 0.75, 2)));
  };
  const IsosurfaceGrid g = grid_of(96, blobs, 0.5);
  const IsosurfaceMarcher m = marcher_of(g);
  std::mt19937 rng(11);
  std::uniform_real_distribution<double> u(0, 1);
  const Point3 centres[2] = {{0.2, 0.7, 0.3}, {0.8, 0.3, 0.75}};
  int hits = 0;
  for (int s = 0; s < 2000; ++s) {
    // From below, aimed near one of the blobs (radius about 0.04).
    const Point3 o{u(rng) * 1.2 - 0.1, u(rng) * 1.2 - 0.1, -0.5};
    const Point3 target = centres[s % 2] + Vec3{u(rng) - 0.5, u(rng) - 0.5, u(rng) - 0.5} * 0.12;
    const Vec3 d = normalize(target - o);
    const auto hit = m.first_hit(o, d, 0, 10);
    // Brute force: every 1/50 voxel, no skipping; the first inside chord [in, out].
    const double fine_step = 1.0 / 96 / 50;
    const auto [in, out] = first_chord(m, o, d, 0, 3.0, fine_step);
    // The walk is exact: it finds every chord the fine march finds, at its entry.
    if (!hit) {
      EXPECT_FALSE(in.has_value()) << "ray " << s << " missed a chord of " << (out ? *out - *in : 1.0);
      continue;
    }
    if (!in) {  // a chord thinner than the fine march's step: the hit must lie on the surface
      EXPECT_NEAR(m.level_offset(o + d * hit->t), 0.0, 1e-6) << "ray " << s << ": a hit where there is no surface";
      continue;
    }
    EXPECT_NEAR(hit->t, *in, fine_step + 1e-9) << "ray " << s;
    ++hits;
  }
  EXPECT_GT(hits, 50);
}

TEST_F(IsosurfaceTest, GrazingRaysFindChordsFarShorterThanAVoxel) {
  // Rays that only graze the sphere cross its inside along chords much shorter than
  // a voxel; a march at half a voxel (the default step) steps over most of them.
  const Point3 c{0.5, 0.5, 0.5};
  const double h = 1.0 / 64;
  const IsosurfaceGrid g = grid_of(64, [&](Point3 p) { return 1.0 - distance(p, c) / 0.3; }, 0.0);
  const IsosurfaceMarcher m = marcher_of(g);
  std::mt19937 rng(13);
  std::normal_distribution<double> gauss;
  std::uniform_real_distribution<double> u(0, 1);
  int short_chords = 0;
  for (int s = 0; s < 400; ++s) {
    const Vec3 d = normalize(Vec3{gauss(rng), gauss(rng), gauss(rng)});
    Vec3 side = cross(d, Vec3{0.3, 0.5, 0.8});
    side = side / length(side);
    // Impact parameters within a fortieth of a voxel of the radius, either side.
    const Point3 o = c - d * 2.0 + side * (0.3 + (u(rng) - 0.5) * h / 20);
    const auto hit = m.first_hit(o, d, 0, 10);
    // The fine march, every 1/400 voxel, for the first chord.
    const double fine_step = h / 400;
    const auto [in, out] = first_chord(m, o, d, 1.5, 2.5, fine_step);
    if (in && out && *out - *in < 0.5 * h) ++short_chords;
    if (!hit) {
      EXPECT_FALSE(in.has_value()) << "ray " << s << " missed a chord of " << (out ? (*out - *in) / h : 1.0) << " voxel";
      continue;
    }
    EXPECT_NEAR(m.level_offset(o + d * hit->t), 0.0, 1e-6) << "ray " << s;
    if (in) {
      EXPECT_NEAR(hit->t, *in, fine_step + 1e-9) << "ray " << s;
    }
  }
  EXPECT_GT(short_chords, 20);  // the test does graze: many chords under half a voxel
}

TEST_F(IsosurfaceTest, LevelOutsideTheValuesIsAnError) {
  EXPECT_THROW(grid_of(8, [](Point3 p) { return p.x; }, 2.0), UsageError);
  EXPECT_THROW(grid_of(8, [](Point3 p) { return p.x; }, -1.0), UsageError);
}

}  // namespace
}  // namespace flowscene

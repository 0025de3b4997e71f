// The reference ray caster's camera and image comparison.
#include "render/camera.h"
#include "render/compare.h"
#include "render/dense_volume.h"
#include "render/emission_absorption.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstring>
#include <limits>
#include <random>
#include <vector>

namespace flowscene {
namespace {

TEST(Camera, ProjectInvertsDirection) {
  CameraDesc d;
  d.position = {2, -3, 1};
  d.look_at = {0.5, 0.5, 0.4};
  d.fov_deg = 37;
  for (int variant = 0; variant < 3; ++variant) {
    const bool ortho = variant == 1;
    d.orthographic = ortho;
    // Variant 2: a perspective lens shifted by (0.1, -0.05) of the picture's width.
    d.shift_x = variant == 2 ? 0.1 : 0.0, d.shift_y = variant == 2 ? -0.05 : 0.0;
    d.ortho_width = 1.7;
    Camera cam(d, 160, 120);
    for (double px : {0.5, 40.25, 80.0, 159.5})
      for (double py : {0.5, 60.0, 119.5}) {
        const CameraRay ray = cam.ray(px, py);
        Point3 p = ray.origin + ray.direction * 2.7;
        double qx, qy;
        ASSERT_TRUE(cam.project(p, qx, qy));
        EXPECT_NEAR(qx, px, 1e-9);
        EXPECT_NEAR(qy, py, 1e-9);
        // The overlay plane's points project back onto their pixel too.
        ASSERT_TRUE(cam.project(cam.image_plane_point(px, py, 0.01), qx, qy));
        EXPECT_NEAR(qx, px, 1e-9);
        EXPECT_NEAR(qy, py, 1e-9);
      }
    // The look-at point is the image centre, moved against a lens shift.
    double cx, cy;
    cam.project(d.look_at, cx, cy);
    EXPECT_NEAR(cx, 80 - d.shift_x * 160, 1e-9);
    EXPECT_NEAR(cy, 60 + d.shift_y * 160, 1e-9);
    const CameraRay left = cam.ray(0, 60), right = cam.ray(160, 60);
    if (ortho) {
      // Parallel rays, ortho_width apart across the picture.
      EXPECT_NEAR(dot(left.direction, right.direction), 1.0, 1e-12);
      EXPECT_NEAR(distance(left.origin, right.origin), 1.7, 1e-12);
    } else if (variant == 0) {
      // fov is the horizontal field of view.
      EXPECT_NEAR(std::acos(dot(left.direction, right.direction)) * 180 / std::numbers::pi, 37, 1e-9);
    }
  }
}

// The tabulated full step (StepTable) against the exact step it replaces, over a
// transfer table with kinks and through 200 steps of a ray: the table's linear
// interpolation of exp(-sa dt) and of the step's radiance errs by less than 1e-6
// of the result, far below an 8-bit step.
TEST(StepTable, MatchesTheExactStep) {
  VolumeDesc d;
  d.transfer.t = {0.0, 0.3, 0.31, 0.7, 1.0};
  d.transfer.absorption = {0.0, 0.0, 0.6, 0.2, 1.0};
  d.transfer.emission = {Rgb{0, 0, 0}, Rgb{0, 0, 0}, Rgb{0.9, 0.4, 0.1}, Rgb{0.2, 0.8, 0.3}, Rgb{1, 1, 1}};
  d.emission = 6, d.absorption = 9, d.emission_color = {1.0, 0.7, 0.5};
  const double dt = 0.5 / 256;
  const StepTable table(d, dt);
  std::mt19937 rng(2);
  std::uniform_real_distribution<double> u(-0.1, 1.1);  // clamped beyond [0, 1], as the march's t
  double T_table = 1, T_exact = 1;
  Rgb L_table{0, 0, 0}, L_exact{0, 0, 0};
  for (int s = 0; s < 200; ++s) {
    const double t = u(rng);
    table.step(t, T_table, L_table);
    double a;
    Rgb e;
    d.transfer.evaluate(std::clamp(t, 0.0, 1.0), a, e);
    emit_and_absorb(d, a, e, dt, T_exact, L_exact);
  }
  EXPECT_NEAR(T_table, T_exact, 1e-6 * T_exact + 1e-12);
  for (int k = 0; k < 3; ++k) EXPECT_NEAR(L_table[k], L_exact[k], 1e-6 * L_exact[k] + 1e-9);
  // Where the table is zero the step changes nothing at all.
  double T = 1;
  Rgb L{0, 0, 0};
  table.step(0.1, T, L);
  EXPECT_EQ(T, 1.0);
  EXPECT_EQ(L[0] + L[1] + L[2], 0.0);
}

// The trace volumes' tabulated step (OpacityStepTable) against the exact step,
// over random opacities through 300 steps, at a weak and a strong absorption.
TEST(OpacityStepTable, MatchesTheExactStep) {
  for (double absorption : {30.0, 2000.0}) {
    const double dt = 0.5 / 256;
    const OpacityStepTable table(absorption, dt);
    std::mt19937 rng(3);
    std::uniform_real_distribution<double> u(0.0, 1.0);
    double T_table = 1, T_exact = 1;
    Rgb L_table{0, 0, 0}, L_exact{0, 0, 0};
    for (int s = 0; s < 300 && T_exact > 1e-4; ++s) {
      const double a = u(rng);
      const Rgb e{3 * a, 2 * a, a};
      table.step(a, a, Rgb{3, 2, 1}, T_table, L_table);
      emit_and_absorb(absorption * a, e, dt, T_exact, L_exact);
    }
    EXPECT_NEAR(T_table, T_exact, 1e-6 * T_exact + 1e-12) << absorption;
    for (int k = 0; k < 3; ++k) EXPECT_NEAR(L_table[k], L_exact[k], 1e-6 * L_exact[k] + 1e-12) << absorption;
  }
}

// A grid with whole leaves, a leaf cut by the box, an active tile, an inactive
// tile of a non-background value and negative coordinates: the dense copy and the
// leaf table read every voxel of the box as an accessor does.
TEST(DenseVolume, CopyAndLeafTableReadAsTheAccessor) {
  openvdb::initialize();
  auto grid = openvdb::FloatGrid::create(-1.0f);
  auto acc = grid->getAccessor();
  std::mt19937 rng(5);
  std::uniform_real_distribution<float> u(0.0f, 1.0f);
  for (int i = -20; i < 13; ++i)
    for (int j = -9; j < 6; ++j)
      for (int k = -3; k < 17; ++k)
        if (u(rng) < 0.3f) acc.setValue(openvdb::Coord(i, j, k), u(rng));
  grid->tree().addTile(1, openvdb::Coord(16, 0, 0), 7.0f, true);    // an active 8^3 tile
  grid->tree().addTile(1, openvdb::Coord(16, 8, 0), 9.0f, false);   // an inactive one
  const openvdb::CoordBBox box(openvdb::Coord(-17, -9, -2), openvdb::Coord(27, 13, 14));
  std::vector<float, LargePageAllocator<float>> dense;
  copy_to_dense(*grid, box, dense);
  const LeafTable<openvdb::FloatGrid> table(grid, box);
  const openvdb::Coord dim = box.dim();
  ASSERT_EQ(dense.size(), std::size_t(dim.x()) * dim.y() * dim.z());
  std::size_t n = 0;
  for (int k = box.min().z(); k <= box.max().z(); ++k)
    for (int j = box.min().y(); j <= box.max().y(); ++j)
      for (int i = box.min().x(); i <= box.max().x(); ++i, ++n) {
        const float want = acc.getValue(openvdb::Coord(i, j, k));
        const bool active_tile = i >= 16 && i < 24 && j < 8 && k >= 0 && k < 8;
        // The dense copy takes inactive tiles as the background (every grid
        // flowscene writes has none); the leaf table reads them as stored.
        ASSERT_EQ(dense[n], active_tile || !(i >= 16 && i < 24 && j >= 8 && k >= 0 && k < 8) ? want : -1.0f)
            << i << " " << j << " " << k;
        ASSERT_EQ(table[table.where(i, j, k)], want) << i << " " << j << " " << k;
      }
}

// The per-axis tables give BlockLayout::where for every voxel of a box that
// starts and ends off the 8^3 blocks' edges, negative coordinates included.
TEST(DenseVolume, BlockPlacesAgreeWithTheLayout) {
  const openvdb::CoordBBox box(openvdb::Coord(-17, -9, 3), openvdb::Coord(27, 13, 30));
  const BlockLayout layout(box);
  const BlockPlaces places(layout, box.min(), box.dim());
  const openvdb::Coord dim = box.dim();
  for (int k = 0; k < dim.z(); ++k)
    for (int j = 0; j < dim.y(); ++j)
      for (int i = 0; i < dim.x(); ++i) {
        const LeafIndex want = layout.where(box.min().x() + i, box.min().y() + j, box.min().z() + k), got = places(i, j, k);
        ASSERT_EQ(got.block, want.block) << i << " " << j << " " << k;
        ASSERT_EQ(got.offset, want.offset) << i << " " << j << " " << k;
      }
}

// The interior trilinear (pairs of doubles) gives sample()'s bits, and both are
// the textbook nested lerp of the eight corners within rounding.
TEST(DenseVolume, SampleInsideGivesSampleBits) {
  DenseVolume dv;
  dv.nx = 13, dv.ny = 11, dv.nz = 9;
  std::mt19937 rng(3);
  std::uniform_real_distribution<float> value(-2.0f, 5.0f);
  dv.values.resize(std::size_t(dv.nx) * dv.ny * dv.nz);
  for (float& v : dv.values) v = value(rng);
  std::uniform_real_distribution<double> x(0.0, dv.nx - 1.0), y(0.0, dv.ny - 1.0), z(0.0, dv.nz - 1.0);
  for (int n = 0; n < 20000; ++n) {
    // Some positions on voxel planes, where a weight is exactly 0.
    const double px = n % 7 == 0 ? std::floor(x(rng)) : x(rng), py = y(rng), pz = n % 5 == 0 ? std::floor(z(rng)) : z(rng);
    if (!(px < dv.nx - 1 && py < dv.ny - 1 && pz < dv.nz - 1)) continue;  // all eight corners inside
    const double inside = dv.sample_inside(px, py, pz), general = dv.sample(px, py, pz);
    ASSERT_EQ(std::memcmp(&inside, &general, sizeof inside), 0) << px << " " << py << " " << pz;
    const int i = int(px), j = int(py), k = int(pz);
    const double fx = px - i, fy = py - j, fz = pz - k;
    double want = 0;
    for (int c = 0; c < 8; ++c) {
      const int di = c & 1, dj = c >> 1 & 1, dk = c >> 2;
      want += (di ? fx : 1 - fx) * (dj ? fy : 1 - fy) * (dk ? fz : 1 - fz) * dv.at(i + di, j + dj, k + dk);
    }
    ASSERT_NEAR(inside, want, 1e-12);
  }
}

// A block's exit from the floors of the position (low bits cleared) is the exit
// from the block std::floor(x / 8) * 8 gives, on both sides of zero.
TEST(DenseVolume, BlockExitFromFloors) {
  DenseVolume dv;
  std::mt19937 rng(8);
  std::uniform_real_distribution<double> pos(-40.0, 40.0), dir(-1.0, 1.0);
  for (int n = 0; n < 20000; ++n) {
    const Vec3 io{pos(rng), pos(rng), pos(rng)}, id{dir(rng), n % 3 == 0 ? 0.0 : dir(rng), dir(rng)};
    const double t = std::abs(pos(rng));
    const double x = io.x + id.x * t, y = io.y + id.y * t, z = io.z + id.z * t;
    double want = 1e300;
    const double p[3] = {x, y, z}, q[3] = {io.x, io.y, io.z}, v[3] = {id.x, id.y, id.z};
    for (int a = 0; a < 3; ++a) {
      const double lo = std::floor(std::floor(p[a]) / 8) * 8;
      if (v[a] != 0) want = std::min(want, ((v[a] > 0 ? lo + 8 : lo) - q[a]) / v[a]);
    }
    ASSERT_EQ(dv.block_exit(io, id, x, y, z), want) << x << " " << y << " " << z;
  }
}

// A dense volume of coverage 1 with some blocks' worth of voxels emptied, so that
// runs of showing, interior blocks end at holes as well as at the array's sides.
DenseVolume volume_with_holes(int nx, int ny, int nz, unsigned seed) {
  DenseVolume dv;
  dv.nx = nx, dv.ny = ny, dv.nz = nz;
  dv.values.assign(std::size_t(nx) * ny * nz, 1.0f);
  std::mt19937 rng(seed);
  std::uniform_int_distribution<int> x(0, nx - 1), y(0, ny - 1), z(0, nz - 1);
  for (int h = 0; h < 6; ++h) {
    const int i0 = x(rng), j0 = y(rng), k0 = z(rng);
    for (int k = k0; k < std::min(nz, k0 + 20); ++k)
      for (int j = j0; j < std::min(ny, j0 + 20); ++j)
        for (int i = i0; i < std::min(nx, i0 + 20); ++i) dv.values[std::size_t(i) + std::size_t(nx) * (j + std::size_t(ny) * k)] = 0;
  }
  dv.flag_blocks_where_any([](float v) { return v > 0; });
  dv.find_clear_runs();
  return dv;
}

// Each block's clear distance is the brute-force chessboard distance to the nearest
// block that does not show or is not interior, or off the array, capped.
TEST(DenseVolume, ClearRunsAreChessboardDistances) {
  const DenseVolume dv = volume_with_holes(150, 139, 131, 4);
  auto bad = [&](int i, int j, int k) {
    if (i < 0 || j < 0 || k < 0 || i >= dv.bx || j >= dv.by || k >= dv.bz) return true;
    return !(dv.interior_block(i, j, k) && dv.shows[std::size_t(i) + std::size_t(dv.bx) * (j + std::size_t(dv.by) * k)]);
  };
  int clear_somewhere = 0, holes = 0;
  for (int k = 0; k < dv.bz; ++k)
    for (int j = 0; j < dv.by; ++j)
      for (int i = 0; i < dv.bx; ++i) {
        int want = DenseVolume::max_clear;
        for (int r = 0; r < want; ++r)  // the least r with a bad block r away
          for (int c = -r; c <= r && want > r; ++c)
            for (int b = -r; b <= r && want > r; ++b)
              for (int a = -r; a <= r && want > r; ++a)
                if (std::max({std::abs(a), std::abs(b), std::abs(c)}) == r && bad(i + a, j + b, k + c)) want = r;
        const int got = dv.clear[std::size_t(i) + std::size_t(dv.bx) * (j + std::size_t(dv.by) * k)];
        ASSERT_EQ(got, want) << i << " " << j << " " << k;
        clear_somewhere += got >= 3, holes += got == 0 && i > 0 && j > 0 && k > 0 && i < dv.bx - 2 && j < dv.by - 2 && k < dv.bz - 2;
      }
  EXPECT_GT(clear_somewhere, 0);  // the volume has long runs, and holes inside
  EXPECT_GT(holes, 0);
}

// The march visits the same samples, with the same positions and flags, whether it
// crosses clear blocks in long runs or block by block, in one piece or in many
// (cut differently in the two), from outside or inside the array, along an axis
// or not, ending outside or inside, stopped early or not. Each sample lies at
// io + tm id, and every sample marked inside has its eight corners in the array.
// With steps longer than a voxel a sample on a block's face, within rounding, may
// be classed by its floor rather than by the run it ends: it can then only be
// left out where its block shows nothing, or be marked not inside.
TEST(DenseVolume, ClearRunsVisitTheSameSamples) {
  const DenseVolume with = volume_with_holes(96, 90, 100, 7);
  DenseVolume without = with;
  without.clear.clear();
  struct Visit {
    double tm, dt, x, y, z;
    bool inside;
    bool operator==(const Visit&) const = default;
  };
  std::mt19937 rng(5);
  std::uniform_real_distribution<double> u(0.0, 1.0);
  const double long_steps[] = {1.0, 1.5, 2.7, 8, 20, 100};
  int long_runs = 0;
  for (int r = 0; r < 1200; ++r) {
    Vec3 d = normalize(Vec3{u(rng) - 0.5, u(rng) - 0.5, u(rng) - 0.5});
    if (r % 5 == 0) {  // along an axis, either way, through voxel centres or faces
      const double sign = (r / 15) % 2 ? 1.0 : -1.0;
      const int axis = (r / 5) % 3;
      d = Vec3{axis == 0 ? sign : 0.0, axis == 1 ? sign : 0.0, axis == 2 ? sign : 0.0};
    }
    const bool from_inside = r % 3 == 0;
    Vec3 io = from_inside ? Vec3{96 * u(rng), 90 * u(rng), 100 * u(rng)}
                          : Vec3{48, 45, 50} - d * 90 + Vec3{20 * u(rng) - 10, 20 * u(rng) - 10, 20 * u(rng) - 10};
    if (r % 5 == 0 && r % 2 == 0) io = Vec3{std::floor(io.x) + 0.5, std::floor(io.y), std::floor(io.z) + 0.5};
    const bool long_step = r % 4 == 3;
    const double step = long_step ? long_steps[(r / 4) % 6] : 0.3 + 0.5 * u(rng);
    const double t1 = r % 7 == 0 ? 20 + 60 * u(rng) : 150 + 30 * u(rng);  // ends inside, or past the array
    const std::size_t stop_after = r % 6 == 1 ? std::size_t(1 + 150 * u(rng)) : std::size_t(-1);
    const bool pieces = r % 2 == 1;
    std::vector<Visit> got[2];
    for (int v = 0; v < 2; ++v) {
      const DenseVolume& dv = v ? without : with;
      auto c = dv.begin_march(io, d, 0.0, t1, step);
      auto keep_going = [&] { return got[v].size() < stop_after; };
      while (c.next_t() < std::numeric_limits<double>::infinity() && keep_going()) {
        const double limit = pieces ? c.next_t() + 40 * u(rng) : std::numeric_limits<double>::infinity();
        dv.march_until(c, limit, keep_going, [&](double tm, double dt, double x, double y, double z, bool inside) {
          got[v].push_back({tm, dt, x, y, z, inside});
          const Vec3 want = io + d * tm;  // to rounding in the magnitudes summed
          const double tol = 1e-12 * (1 + std::abs(io.x) + std::abs(io.y) + std::abs(io.z) + std::abs(tm));
          ASSERT_NEAR(x, want.x, tol) << r;
          ASSERT_NEAR(y, want.y, tol) << r;
          ASSERT_NEAR(z, want.z, tol) << r;
          if (inside) {
            ASSERT_TRUE(x >= 0 && y >= 0 && z >= 0 && int(x) + 1 < dv.nx && int(y) + 1 < dv.ny && int(z) + 1 < dv.nz)
                << r << ": " << x << " " << y << " " << z;
          }
        });
      }
    }
    long_runs += got[0].size() > 100;
    if (!long_step || step <= 1.0) {
      ASSERT_EQ(got[0].size(), got[1].size()) << r;
      for (std::size_t s = 0; s < got[0].size(); ++s) ASSERT_TRUE(got[0][s] == got[1][s]) << r << " " << s;
      continue;
    }
    // Long steps: the runs take a subset of the block-by-block samples, at the same
    // places, and leave out only samples in blocks that show nothing.
    std::size_t j = 0;
    for (const Visit& b : got[1]) {
      if (j < got[0].size() && got[0][j].tm == b.tm) {
        const Visit& a = got[0][j++];
        ASSERT_TRUE(a.dt == b.dt && a.x == b.x && a.y == b.y && a.z == b.z && (a.inside == b.inside || !a.inside)) << r;
      } else {
        ASSERT_FALSE(with.block_shows(b.x, b.y, b.z)) << r << ": left out a sample at " << b.x << " " << b.y << " " << b.z;
      }
    }
    ASSERT_EQ(j, got[0].size()) << r << ": a sample the block-by-block march does not take";
  }
  EXPECT_GT(long_runs, 300);
}

TEST(Compare, KnownMetrics) {
  Image a(10, 10), b(10, 10);
  for (std::size_t i = 3; i < a.rgba.size(); i += 4) a.rgba[i] = b.rgba[i] = 1.0f;  // opaque
  EXPECT_TRUE(std::isinf(compare_images(a, b).psnr));
  // One channel of one pixel off by 0.3: mse = 0.09 / 300.
  b.pixel(3, 4)[1] = 0.3f;
  ImageMetrics m = compare_images(a, b);
  EXPECT_NEAR(m.rmse, std::sqrt(0.09 / 300), 1e-7);
  EXPECT_NEAR(m.psnr, 20 * std::log10(1 / std::sqrt(0.09 / 300)), 1e-5);
  EXPECT_NEAR(m.max_abs, 0.3, 1e-7);
  EXPECT_NEAR(m.differing_fraction, 0.01, 1e-12);
}

// With transparency the colours count premultiplied (a clear pixel's colour means
// nothing) and alpha is a fourth channel.
TEST(Compare, TransparentImagesComparePremultiplied) {
  Image a(10, 10), b(10, 10);
  for (std::size_t i = 3; i < a.rgba.size(); i += 4) a.rgba[i] = b.rgba[i] = 1.0f;
  a.pixel(0, 0)[3] = b.pixel(0, 0)[3] = 0.0f;
  a.pixel(0, 0)[0] = 0.9f;  // colour under alpha 0: no difference
  EXPECT_TRUE(std::isinf(compare_images(a, b).psnr));
  b.pixel(5, 5)[3] = 0.5f;  // coverage 1 against 0.5 on a black pixel: only alpha differs
  const ImageMetrics m = compare_images(a, b);
  EXPECT_NEAR(m.rmse, std::sqrt(0.25 / 400), 1e-7);
  EXPECT_NEAR(m.max_abs, 0.5, 1e-7);
}

}  // namespace
}  // namespace flowscene

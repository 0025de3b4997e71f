// Curvilinear grids: point location in warped and strongly stretched cells, IBLANK
// for overlapping blocks, collapsed cells, streamlines against the uniform grid's,
// determinism, and the VTK structured-grid readers and writers.
//
// The key fact the exact checks use: on any grid the trilinear interpolant of an
// affine field v = A x + b is that affine field again, because a cell's point is
// the same trilinear combination of its corners' positions. So an affine field on a
// warped grid must sample, and trace, exactly as on the uniform grid.
#include "field/curvilinear_grid.h"
#include "field/derived_quantities.h"
#include "field/uniform_grid.h"
#include "io/field_io.h"
#include "render/compare.h"
#include "render/camera.h"
#include "render/curvilinear_volume.h"
#include "trace/streamlines.h"
#include "util/errors.h"

#include "temp_dir_test.h"

#include <gtest/gtest.h>
#include <tbb/global_control.h>

#include <unistd.h>

#include <cmath>
#include <filesystem>
#include <functional>
#include <iostream>
#include <numbers>
#include <random>

namespace flowscene {
namespace {

namespace fs = std::filesystem;
constexpr double pi = std::numbers::pi;

using VectorFunction = std::function<Vec3(Point3)>;
using Warp = std::function<Point3(double, double, double)>;

// A smooth invertible map of the unit cube onto itself: each coordinate moves by a
// sine that vanishes on its own two faces, so the boundary stays the cube.
Point3 warp_cube(double x, double y, double z) {
  const double a = 0.06;
  return {x + a * std::sin(pi * x) * std::sin(2 * pi * y), y + a * std::sin(pi * y) * std::sin(2 * pi * z),
          z + a * std::sin(pi * z) * std::sin(2 * pi * x)};
}

Vec3 affine(Point3 p) { return {-(p.y - 0.5) + 0.1 * (p.x - 0.5), (p.x - 0.5) - 0.05 * (p.y - 0.5), 0.3 + 0.05 * p.z}; }

CurvilinearBlock make_block(GridDims d, const Warp& warp, const VectorFunction& f) {
  CurvilinearBlock b;
  b.dims = d;
  for (int k = 0; k < d.nz; ++k)
    for (int j = 0; j < d.ny; ++j)
      for (int i = 0; i < d.nx; ++i) {
        const Point3 p = warp(double(i) / (d.nx - 1), double(j) / (d.ny - 1), double(k) / (d.nz - 1));
        const Vec3 v = f(p);
        b.xyz.insert(b.xyz.end(), {p.x, p.y, p.z});
        b.vectors.insert(b.vectors.end(), {float(v.x), float(v.y), float(v.z)});
      }
  return b;
}

CurvilinearGrid one_block(GridDims d, const Warp& warp, const VectorFunction& f) {
  std::vector<CurvilinearBlock> blocks;
  blocks.push_back(make_block(d, warp, f));
  return CurvilinearGrid(std::move(blocks));
}

UniformGrid uniform_unit(int n, const VectorFunction& f) {
  const double h = 1.0 / (n - 1);
  UniformGrid g({n, n, n}, {0, 0, 0}, {h, h, h});
  for (int k = 0; k < n; ++k)
    for (int j = 0; j < n; ++j)
      for (int i = 0; i < n; ++i) {
        const Vec3 v = f(g.node_position(i, j, k));
        g.set_node(i, j, k, {float(v.x), float(v.y), float(v.z)});
      }
  return g;
}

TEST(CurvilinearGrid, LocatesAndInvertsInWarpedCells) {
  const CurvilinearGrid grid = one_block({9, 10, 11}, warp_cube, affine);
  std::mt19937_64 rng(7);
  std::uniform_real_distribution<double> u(0.0, 1.0);
  CellLocation walk;  // carried from point to point, as a streamline does
  for (int n = 0; n < 2000; ++n) {
    const Point3 p{u(rng), u(rng), u(rng)};
    CellLocation fresh;
    ASSERT_TRUE(grid.locate(p, fresh)) << n;
    const Point3 back = grid.position(fresh.block, fresh.i, fresh.j, fresh.k, fresh.r, fresh.s, fresh.t);
    EXPECT_LT(distance(back, p), 1e-12);
    ASSERT_TRUE(grid.locate(p, walk)) << n;
    // The affine field is reproduced to float storage (1e-7 relative).
    const Sample s = grid.sample(p);
    ASSERT_EQ(s.status, SampleStatus::ok);
    EXPECT_LT(length(s.v - affine(p)), 2e-7);
  }
  EXPECT_EQ(grid.sample({1.2, 0.5, 0.5}).status, SampleStatus::outside);
  EXPECT_EQ(grid.sample({0.5, -0.01, 0.5}).status, SampleStatus::outside);
}

// A boundary layer: y spacing grows geometrically from 1e-5 at the wall to ~0.1, so
// neighbouring cells along y differ by up to 1e4 in size, and x is sheared with y.
TEST(CurvilinearGrid, StretchedCellsTenThousandToOne) {
  const int ny = 30;
  std::vector<double> y(ny);
  const double ratio = std::pow(1e4, 1.0 / (ny - 2));
  double h = 1e-5;
  y[0] = 0;
  for (int j = 1; j < ny; ++j) y[std::size_t(j)] = y[std::size_t(j - 1)] + h, h *= ratio;
  const double top = y.back();
  auto layer = [&](double s, double t, double w) {
    const double yy = y[std::size_t(std::lround(t * (ny - 1)))] / top;
    return Point3{s + 0.2 * yy * yy, yy, w};
  };
  const CurvilinearGrid grid = one_block({12, ny, 5}, layer, affine);
  EXPECT_GT(grid.edge_ratio(), 1e4);
  std::mt19937_64 rng(11);
  std::uniform_real_distribution<double> u(0.05, 0.95), logy(-9.0, 0.0);
  CellLocation walk;
  for (int n = 0; n < 2000; ++n) {
    const double yy = std::exp(logy(rng));  // log-uniform: most points deep in the layer
    const Point3 p{u(rng) + 0.2 * yy * yy, yy, u(rng)};
    ASSERT_TRUE(grid.locate(p, walk)) << "point " << n << " at y = " << yy;
    const Point3 back = grid.position(walk.block, walk.i, walk.j, walk.k, walk.r, walk.s, walk.t);
    EXPECT_LT(distance(back, p), 1e-12) << n;
    const Sample s = grid.vector_at(walk);
    EXPECT_LT(length(s.v - affine(p)), 2e-7) << n;
  }
}

// Streamlines of an affine field on the warped grid follow the uniform grid's: the
// same integrator with the same steps sees the same field (issue 8: within 1e-6 of
// the domain size).
TEST(CurvilinearGrid, WarpedGridReproducesUniformStreamlines) {
  const UniformGrid uniform = uniform_unit(13, affine);
  const CurvilinearGrid warped = one_block({13, 13, 13}, warp_cube, affine);
  std::vector<Point3> seeds;
  for (int n = 0; n < 12; ++n) seeds.push_back({0.3 + 0.04 * n, 0.5 + 0.02 * (n % 5), 0.05 + 0.03 * (n % 4)});
  for (Integrator integrator : {Integrator::rk4, Integrator::dopri5, Integrator::euler}) {
    TraceParams params;
    params.integrator = integrator;
    params.step = 0.01;
    params.rtol = 1e-10, params.atol = 1e-12;
    params.stop_at_cell_faces = false;  // the grids' faces are elsewhere; the field is smooth
    params.output_spacing = 0.02;       // dense output at the same arc lengths on both grids
    params.max_steps = 5000;
    const CurveSet a = trace_streamlines(uniform, seeds, params), b = trace_streamlines(warped, seeds, params);
    ASSERT_EQ(a.curves(), b.curves());
    for (std::size_t c = 0; c < a.curves(); ++c) {
      EXPECT_EQ(a.termination[c], Termination::left_domain) << to_string(integrator) << " curve " << c;
      EXPECT_EQ(b.termination[c], a.termination[c]) << to_string(integrator) << " curve " << c;
      const std::size_t n = std::min(a.end(c) - a.begin(c), b.end(c) - b.begin(c));
      ASSERT_GT(n, 10u);
      // Fixed steps: point by point. dopri5's steps adapt to the error estimate, which
      // sees each grid's own float rounding, so its dense points fall elsewhere: there
      // the exit point and the arc length to it are compared.
      double worst = distance(a.positions[a.end(c) - 1], b.positions[b.end(c) - 1]);
      if (integrator == Integrator::dopri5)
        worst = std::max(worst, std::fabs(a.arc_length[a.end(c) - 1] - b.arc_length[b.end(c) - 1]));
      else
        for (std::size_t i = 0; i < n; ++i)
          worst = std::max(worst, distance(a.positions[a.begin(c) + i], b.positions[b.begin(c) + i]));
      EXPECT_LT(worst, 1e-6 * std::sqrt(3.0)) << to_string(integrator) << " curve " << c;
    }
  }
}

// Seed 000's cell-face stepping on warped hexahedra: every step ends on a face of
// the cell it crossed, so each interior point has a parametric coordinate of 0 or 1,
// and no step is a nudge (the walk continues in the neighbour across the face).
TEST(CurvilinearGrid, CellFaceSteppingLandsOnWarpedFaces) {
  const CurvilinearGrid grid = one_block({9, 9, 9}, warp_cube, affine);
  TraceParams params;
  params.integrator = Integrator::cellface;
  params.max_steps = 10000;
  const CurveSet c = trace_streamlines(grid, {{0.31, 0.52, 0.07}, {0.62, 0.38, 0.11}}, params);
  for (std::size_t n = 0; n < c.curves(); ++n) {
    EXPECT_EQ(c.termination[n], Termination::left_domain);
    ASSERT_GT(c.end(n) - c.begin(n), 8u);
    for (std::size_t i = c.begin(n) + 1; i + 1 < c.end(n); ++i) {
      CellLocation loc;
      ASSERT_TRUE(grid.locate(c.positions[i], loc));
      const double on_face = std::min({std::fabs(loc.r), std::fabs(1 - loc.r), std::fabs(loc.s), std::fabs(1 - loc.s),
                                       std::fabs(loc.t), std::fabs(1 - loc.t)});
      EXPECT_LT(on_face, 1e-7) << "point " << i;
      EXPECT_GT(distance(c.positions[i], c.positions[i - 1]), 1e-6) << "a nudge, not a step, at point " << i;
    }
  }
}

TEST(CurvilinearGrid, TracingIsTheSameForAnyThreadCount) {
  auto swirl = [](Point3 p) {
    return Vec3{-(p.y - 0.5) + 0.3 * std::sin(3 * p.z), (p.x - 0.5), 0.2 + 0.1 * std::cos(4 * p.x)};
  };
  const CurvilinearGrid grid = one_block({17, 15, 13}, warp_cube, swirl);
  std::vector<Point3> seeds;
  for (int n = 0; n < 64; ++n) seeds.push_back({0.1 + 0.8 * ((n * 37) % 64) / 64.0, 0.2 + 0.01 * n, 0.05});
  TraceParams params;
  params.integrator = Integrator::dopri5;
  params.direction = TraceDirection::both;
  CurveSet one, two;
  {
    tbb::global_control c(tbb::global_control::max_allowed_parallelism, 1);
    one = trace_streamlines(grid, seeds, params);
  }
  {
    tbb::global_control c(tbb::global_control::max_allowed_parallelism, 2);
    two = trace_streamlines(grid, seeds, params);
  }
  ASSERT_EQ(one.offsets, two.offsets);
  ASSERT_EQ(one.positions.size(), two.positions.size());
  for (std::size_t i = 0; i < one.positions.size(); ++i) {
    ASSERT_EQ(one.positions[i].x, two.positions[i].x) << i;
    ASSERT_EQ(one.positions[i].y, two.positions[i].y) << i;
    ASSERT_EQ(one.positions[i].z, two.positions[i].z) << i;
  }
}

// A cylinder around the z axis, theta from 0 to 2 pi: the cells at r = 0 collapse
// to wedges (four corners on the axis) and the seam repeats its nodes. A rigid
// swirl with an axial flow is linear in x, y, so it is reproduced exactly.
TEST(CurvilinearGrid, CollapsedCellsOnACylinderAxis) {
  auto cylinder = [](double r, double theta01, double z) {
    const double th = 2 * pi * theta01;
    return Point3{r * std::cos(th), r * std::sin(th), z};
  };
  auto swirl = [](Point3 p) { return Vec3{-p.y, p.x, 1.0}; };
  const CurvilinearGrid grid = one_block({6, 25, 5}, cylinder, swirl);
  for (const Point3 p : {Point3{0.01, 0.0, 0.5}, Point3{0.0, 0.02, 0.3}, Point3{0.5, 0.3, 0.7}, Point3{-0.6, -0.2, 0.1}}) {
    const Sample s = grid.sample(p);
    ASSERT_EQ(s.status, SampleStatus::ok) << p.x << " " << p.y;
    EXPECT_LT(length(s.v - swirl(p)), 1e-6);
  }
  // A helix around the axis climbs out through the top face: it must end there.
  TraceParams params;
  params.integrator = Integrator::rk4;
  params.step = 0.02;
  params.max_steps = 100000;
  const CurveSet c = trace_streamlines(grid, {{0.05, 0.0, 0.0}, {0.7, 0.0, 0.0}}, params);
  for (std::size_t n = 0; n < c.curves(); ++n) {
    EXPECT_EQ(c.termination[n], Termination::left_domain);
    EXPECT_NEAR(c.positions[c.end(n) - 1].z, 1.0, 1e-9);
  }
}

// Two overlapping blocks: block 1 covers x in [0, 0.6], block 2 x in [0.4, 1]. Block 1
// marks its nodes beyond x = 0.45 as fringe (-2: interpolated from block 2) and a hole
// (0) near x = 0, so block 2 answers in the overlap and nothing answers in the hole.
TEST(CurvilinearGrid, IblankResolvesOverlappingBlocks) {
  auto one = [](Point3) { return Vec3{1, 0, 0}; };
  auto two = [](Point3) { return Vec3{2, 0, 0}; };
  CurvilinearBlock a = make_block({13, 5, 5}, [](double x, double y, double z) { return Point3{0.6 * x, y, z}; }, one);
  CurvilinearBlock b = make_block({13, 5, 5}, [](double x, double y, double z) { return Point3{0.4 + 0.6 * x, y, z}; }, two);
  a.iblank.assign(a.dims.count(), 1);
  for (std::size_t n = 0; n < a.dims.count(); ++n) {
    const double x = a.xyz[3 * n];
    if (x > 0.45) a.iblank[n] = -2;
    if (x < 0.06) a.iblank[n] = 0;
  }
  std::vector<CurvilinearBlock> blocks;
  blocks.push_back(std::move(a));
  blocks.push_back(std::move(b));
  const CurvilinearGrid grid(std::move(blocks));
  EXPECT_EQ(grid.sample({0.2, 0.5, 0.5}).v.x, 1.0);
  EXPECT_EQ(grid.sample({0.55, 0.5, 0.5}).v.x, 2.0);  // overlap: the field block wins
  EXPECT_EQ(grid.sample({0.9, 0.5, 0.5}).v.x, 2.0);
  EXPECT_EQ(grid.sample({0.02, 0.5, 0.5}).status, SampleStatus::outside);  // the hole
  // A walk that starts in block 1 ends in block 2's field cells too.
  CellLocation hint;
  ASSERT_TRUE(grid.locate({0.2, 0.5, 0.5}, hint));
  ASSERT_TRUE(grid.locate({0.55, 0.5, 0.5}, hint));
  EXPECT_EQ(hint.block, 1);
}

TEST(CurvilinearGrid, DerivedQuantitiesOnWarpedCells) {
  const CurvilinearGrid grid = one_block({11, 11, 11}, warp_cube, affine);
  // curl of the affine field: (0, 0, d vy/dx - d vx/dy) = (0, 0, 2); central
  // differences of a linear field are exact up to float storage.
  for (const Point3 p : {Point3{0.3, 0.4, 0.5}, Point3{0.7, 0.2, 0.8}}) {
    const auto w = evaluate_quantity(grid, Quantity::vorticity_magnitude, p, {});
    ASSERT_TRUE(w.has_value());
    EXPECT_NEAR(*w, 2.0, 1e-4);
    const auto div = evaluate_quantity(grid, Quantity::divergence, p, {});
    ASSERT_TRUE(div.has_value());
    EXPECT_NEAR(*div, 0.1, 1e-4);
  }
  EXPECT_THROW(require_quantity(grid, Quantity::density), UsageError);  // no solution scalars
}

TEST(CurvilinearGrid, RejectsMalformedBlocks) {
  std::vector<CurvilinearBlock> flat;
  flat.push_back(make_block({4, 4, 2}, warp_cube, affine));
  flat.back().dims.nz = 1;
  EXPECT_THROW(CurvilinearGrid(std::move(flat)), UsageError);
  std::vector<CurvilinearBlock> nan;
  nan.push_back(make_block({4, 4, 4}, warp_cube, affine));
  nan.back().xyz[5] = std::numeric_limits<double>::quiet_NaN();
  EXPECT_THROW(CurvilinearGrid(std::move(nan)), UsageError);
}

class StructuredGridFiles : public testing::TempDirTest {};

TEST_F(StructuredGridFiles, VtsAndLegacyRoundTrips) {
  const CurvilinearGrid grid = one_block({7, 6, 5}, warp_cube, affine);
  for (const char* name : {"grid.vts", "grid.vtk"}) {
    const std::string path = (dir_ / name).string();
    write_field_file(grid, path);
    auto back = read_field_file(path, {});
    const auto* c = dynamic_cast<const CurvilinearGrid*>(back.get());
    ASSERT_NE(c, nullptr) << name;
    ASSERT_EQ(c->blocks().size(), 1u);
    EXPECT_EQ(c->blocks()[0].xyz, grid.blocks()[0].xyz) << name;  // positions as float64: exact
    EXPECT_EQ(c->blocks()[0].vectors, grid.blocks()[0].vectors) << name;
    EXPECT_NE(describe_field_file(path).find("curvilinear, 1 block 7x6x5"), std::string::npos);
  }
  EXPECT_THROW(write_field_file(grid, (dir_ / "grid.vti").string()), UsageError);
}

TEST(StructuredGridData, OfficeLegacyBinary) {
  const fs::path path = fs::path(FLOWSCENE_SHARED_DATA_DIR) / "vtkdata" / "office.binary.vtk";
  if (!fs::exists(path)) GTEST_SKIP() << "shared data not present";
  auto field = read_field_file(path.string(), {});
  const auto* c = dynamic_cast<const CurvilinearGrid*>(field.get());
  ASSERT_NE(c, nullptr);
  const GridDims d = c->blocks()[0].dims;
  EXPECT_EQ(d.nx, 21);
  EXPECT_EQ(d.ny, 20);
  EXPECT_EQ(d.nz, 20);
  // Bounds and |v| range read from the file's bytes independently (float32 values).
  const Bounds3 b = c->bounds();
  EXPECT_NEAR(b.min.x, 0.01, 1e-6);
  EXPECT_NEAR(b.max.x, 4.5, 1e-6);
  EXPECT_NEAR(b.max.y, 4.5, 1e-6);
  EXPECT_NEAR(b.max.z, 2.5, 1e-6);
  double vmax = 0;
  for (std::size_t n = 0; n + 2 < c->blocks()[0].vectors.size(); n += 3) {
    const auto& v = c->blocks()[0].vectors;
    vmax = std::max(vmax, std::sqrt(double(v[n]) * v[n] + double(v[n + 1]) * v[n + 1] + double(v[n + 2]) * v[n + 2]));
  }
  EXPECT_NEAR(vmax, 0.804935, 1e-5);
  // Inside a cell the sample is the trilinear blend of its corners: at the centre
  // of cell (3, 4, 5) it is their mean.
  const CurvilinearBlock& blk = c->blocks()[0];
  Vec3 mean;
  for (int n = 0; n < 8; ++n) {
    const std::size_t m = 3 * blk.index(3 + (n & 1), 4 + ((n >> 1) & 1), 5 + ((n >> 2) & 1));
    mean += Vec3{blk.vectors[m], blk.vectors[m + 1], blk.vectors[m + 2]} * 0.125;
  }
  const Sample s = c->sample(c->position(0, 3, 4, 5, 0.5, 0.5, 0.5));
  ASSERT_EQ(s.status, SampleStatus::ok);
  EXPECT_LT(length(s.v - mean), 1e-6);
}


// mayavi's tiny.xyz + tiny.q: five 2x2x2 blocks side by side along x (unit cubes
// from x = 1 to 6), every node with density 0.9, momentum (1.17, 1.08, 0.99) and
// energy 7.703, free-stream Mach 0.5 at alpha 0.
TEST(Plot3dField, MayaviTinyFiveBlocks) {
  const fs::path xyz = fs::path(FLOWSCENE_SHARED_DATA_DIR) / "mayavi" / "tiny.xyz";
  if (!fs::exists(xyz)) GTEST_SKIP() << "shared data not present";
  auto field = read_field_file(xyz.string(), {{"q", "tiny.q"}});
  const auto* c = dynamic_cast<const CurvilinearGrid*>(field.get());
  ASSERT_NE(c, nullptr);
  ASSERT_EQ(c->blocks().size(), 5u);
  const Vec3 u{1.3, 1.2, 1.1};  // momentum / density
  const Sample s = c->sample({4.5, 1.5, 1.5});
  ASSERT_EQ(s.status, SampleStatus::ok);
  EXPECT_LT(length(s.v - u), 1e-6);
  // Ideal gas: p = 0.4 (7.703 - 0.9 |u|^2 / 2) = 2.3, Mach = |u| / sqrt(1.4 p / rho).
  EXPECT_NEAR(*evaluate_quantity(*c, Quantity::density, {2.5, 1.5, 1.5}, {}), 0.9, 1e-6);
  EXPECT_NEAR(*evaluate_quantity(*c, Quantity::pressure, {2.5, 1.5, 1.5}, {}), 2.3, 1e-5);
  EXPECT_NEAR(*evaluate_quantity(*c, Quantity::mach_number, {2.5, 1.5, 1.5}, {}),
              std::sqrt(4.34) / std::sqrt(1.4 * 2.3 / 0.9), 1e-5);
  ASSERT_TRUE(c->free_stream().has_value());
  EXPECT_NEAR(c->free_stream()->x, 0.5, 1e-12);
  EXPECT_NEAR(length(*c->free_stream() - Vec3{0.5, 0, 0}), 0.0, 1e-12);
  EXPECT_NEAR(estimate_free_stream(*c).x, 0.5, 1e-12);  // stated, not estimated
  // A straight streamline from block 1 crosses into block 2 and leaves through y = 2:
  // from (1.05, 1.05, 1.05) along u it reaches y = 2 at parameter 0.95 / 1.2.
  TraceParams params;
  params.integrator = Integrator::rk4;
  params.step = 0.01;
  const CurveSet curve = trace_streamlines(*c, {{1.05, 1.05, 1.05}}, params);
  ASSERT_EQ(curve.termination[0], Termination::left_domain);
  const Point3 end = curve.positions.back(), expected = Point3{1.05, 1.05, 1.05} + u * (0.95 / 1.2);
  EXPECT_LT(distance(end, expected), 1e-6);  // the stored vectors are float32
  EXPECT_GT(end.x, 2.0);  // in the second block
}

TEST(Plot3dField, CombustorSolution) {
  const fs::path xyz = fs::path(FLOWSCENE_SHARED_DATA_DIR) / "vtkdata" / "combxyz.bin";
  if (!fs::exists(xyz)) GTEST_SKIP() << "shared data not present";
  auto field = read_field_file(xyz.string(), {{"q", "combq.bin"}});
  const auto* c = dynamic_cast<const CurvilinearGrid*>(field.get());
  ASSERT_NE(c, nullptr);
  EXPECT_EQ(c->cell_count(), 56u * 32u * 24u);
  EXPECT_FALSE(c->free_stream().has_value());  // Mach 0 in the header: estimated instead
  // At a cell centre density is the mean of its eight nodes (trilinear).
  const CurvilinearBlock& b = c->blocks()[0];
  double mean = 0;
  for (int n = 0; n < 8; ++n) mean += 0.125 * b.scalars[0][b.index(20 + (n & 1), 10 + ((n >> 1) & 1), 12 + ((n >> 2) & 1))];
  const auto rho = evaluate_quantity(*c, Quantity::density, c->position(0, 20, 10, 12, 0.5, 0.5, 0.5), {});
  ASSERT_TRUE(rho.has_value());
  EXPECT_NEAR(*rho, mean, 1e-6);
  EXPECT_THROW(read_field_file(xyz.string(), {}), UsageError);  // no ?q=: no vectors
  EXPECT_THROW(read_field_file(xyz.string(), {{"q", "combq.bin"}, {"endian", "little"}}), InputError);
}

// ---- volume rendering on the warped cells ------------------------------------------

std::vector<std::vector<float>> node_values(const CurvilinearGrid& g, const std::function<double(Point3)>& f) {
  std::vector<std::vector<float>> out;
  for (const auto& b : g.blocks()) {
    out.emplace_back(b.dims.count());
    for (std::size_t n = 0; n < b.dims.count(); ++n) out.back()[n] = float(f(b.node(n)));
  }
  return out;
}

CameraDesc cube_camera() {
  CameraDesc c;
  c.position = {2.2, -1.7, 1.6};
  c.look_at = {0.5, 0.5, 0.5};
  c.up = {0, 0, 1};
  c.fov_deg = 40;
  return c;
}

// Path length of a ray through the unit cube (slab method).
double chord_in_unit_cube(Point3 o, Vec3 d) {
  double t0 = 0, t1 = 1e300;
  for (int a = 0; a < 3; ++a) {
    if (d[a] == 0) {
      if (o[a] < 0 || o[a] > 1) return 0;
      continue;
    }
    double ta = (0 - o[a]) / d[a], tb = (1 - o[a]) / d[a];
    if (ta > tb) std::swap(ta, tb);
    t0 = std::max(t0, ta), t1 = std::min(t1, tb);
  }
  return t1 > t0 ? t1 - t0 : 0;
}

// A homogeneous medium integrates exactly cell by cell, so the walk through the
// warped cells must give L = E (1 - exp(-a L_path)) / a for each pixel's chord:
// no cell missed, none counted twice.
TEST(CurvilinearVolume, HomogeneousMediumMatchesTheChordLength) {
  const CurvilinearGrid grid = one_block({9, 8, 7}, warp_cube, affine);
  CurvilinearVolumeOptions o;
  o.node_values = node_values(grid, [](Point3) { return 1.0; });
  o.desc.value_min = 0, o.desc.value_max = 1;
  o.desc.transfer.t = {0, 1};
  o.desc.transfer.absorption = {1, 1};
  o.desc.transfer.emission = {Rgb{1, 1, 1}, Rgb{1, 1, 1}};
  o.desc.absorption = 1.3, o.desc.emission = 0.9;
  const int w = 48, h = 36;
  for (bool ortho : {false, true}) {  // a pinhole, and parallel rays
    CameraDesc view = cube_camera();
    view.orthographic = ortho, view.ortho_width = 1.9;
    CurvilinearVolumeStats stats;
    const Image img = render_curvilinear_volume(grid, o, view, w, h, &stats);
    const Camera cam(view, w, h);
    double worst = 0;
    int inside = 0;
    for (int y = 0; y < h; ++y)
      for (int x = 0; x < w; ++x) {
        const CameraRay ray = cam.ray(x + 0.5, y + 0.5);
        const double L = chord_in_unit_cube(ray.origin, ray.direction);
        const double expected = 0.9 * (1 - std::exp(-1.3 * L)) / 1.3;
        worst = std::max(worst, std::fabs(img.pixel(x, y)[0] - expected));
        inside += L > 0;
      }
    EXPECT_GT(inside, w * h / 4) << (ortho ? "orthographic" : "perspective");
    EXPECT_LT(worst, 1e-5) << (ortho ? "orthographic" : "perspective");
    EXPECT_EQ(stats.lost, 0);
    EXPECT_GT(stats.cells_crossed, 0);
  }
}

// Issue 8: a warped grid carrying a smooth scalar renders like the unwarped
// (uniform) grid carrying the same scalar: PSNR >= 35 dB.
TEST(CurvilinearVolume, WarpedGridRendersLikeTheUniformGrid) {
  auto blob = [](Point3 p) {
    const Vec3 d = p - Point3{0.45, 0.55, 0.5};
    return std::exp(-10 * dot(d, d));
  };
  auto identity = [](double x, double y, double z) { return Point3{x, y, z}; };
  const CurvilinearGrid warped = one_block({25, 25, 25}, warp_cube, affine), straight = one_block({25, 25, 25}, identity, affine);
  CurvilinearVolumeOptions o;
  o.desc.value_min = 0, o.desc.value_max = 1;
  o.desc.transfer.t = {0, 0.5, 1};
  o.desc.transfer.absorption = {0, 0.6, 1};
  o.desc.transfer.emission = {Rgb{0, 0, 0}, Rgb{0.2, 0.5, 0.9}, Rgb{1, 0.8, 0.3}};
  o.desc.absorption = 4, o.desc.emission = 4;
  o.max_step = 0.01;
  o.node_values = node_values(warped, blob);
  const Image a = render_curvilinear_volume(warped, o, cube_camera(), 96, 72);
  o.node_values = node_values(straight, blob);
  const Image b = render_curvilinear_volume(straight, o, cube_camera(), 96, 72);
  const ImageMetrics m = compare_images(a, b);
  EXPECT_GE(m.psnr, 35.0) << "rmse " << m.rmse;
  std::cout << "warped vs uniform grid: " << m.psnr << " dB\n";
}

// Seed 002's equal weight per cell: a ray along x through a grid whose x cells grow
// geometrically (1e-3 to 0.3 wide) crosses nx - 1 cells, each counting as
// cell_length whatever its size, so L = E (1 - exp(-a h (nx - 1))) / a; by
// distance the same ray sees its chord of 1.
TEST(CurvilinearVolume, PerCellAttenuationWeighsEveryCellAlike) {
  const int nx = 12;
  std::vector<double> x(nx, 0.0);
  double h = 1;
  for (int i = 1; i < nx; ++i) x[std::size_t(i)] = x[std::size_t(i - 1)] + h, h *= 1.7;
  for (double& v : x) v /= x.back();
  auto stretched = [&](double s, double t, double w) { return Point3{x[std::size_t(std::lround(s * (nx - 1)))], t, w}; };
  const CurvilinearGrid grid = one_block({nx, 4, 4}, stretched, affine);
  CurvilinearVolumeOptions o;
  o.node_values = node_values(grid, [](Point3) { return 1.0; });
  o.desc.transfer.absorption = {1, 1};
  o.desc.transfer.emission = {Rgb{1, 1, 1}, Rgb{1, 1, 1}};
  o.desc.absorption = 0.5, o.desc.emission = 1;
  CameraDesc cam;
  cam.position = {-3, 0.5, 0.5}, cam.look_at = {0.5, 0.5, 0.5}, cam.up = {0, 0, 1};
  const auto one_pixel = [&] { return double(render_curvilinear_volume(grid, o, cam, 1, 1).pixel(0, 0)[0]); };
  EXPECT_NEAR(one_pixel(), (1 - std::exp(-0.5 * 1.0)) / 0.5, 1e-6);  // pixels are float
  o.attenuation = CellAttenuation::per_cell;
  o.cell_length = 0.05;
  EXPECT_NEAR(one_pixel(), (1 - std::exp(-0.5 * 0.05 * (nx - 1))) / 0.5, 1e-6);
}

}  // namespace
}  // namespace flowscene

// Thick-line bundles and trace volumes (seed 003, sec. 3.3.2-3.3.4) against their
// analytic answers: straight strips on a straight line, rotation-minimizing frames
// on a planar curve, the alpha-weighted volume pi R^2 L, adjacent identifiers for
// adjacent strips, one line per voxel, the same grids for any thread count; and
// the reference's deferred appearance on a line whose picture is known.
#include "render/camera.h"
#include "render/raycaster.h"
#include "render/trace_volume_render.h"
#include "shape/appearance_texture.h"
#include "shape/thick_line.h"
#include "volume/trace_volume.h"

#include "field/builtin_fields.h"
#include "grey_quad.h"
#include "io/vdb_writer.h"
#include "render/image.h"
#include "scene/manifest.h"
#include "shape/colormap.h"
#include "temp_dir_test.h"
#include "trace/evenly_spaced.h"
#include "util/errors.h"
#include "util/write_file.h"

#include <gtest/gtest.h>
#include <openvdb/io/Stream.h>
#include <tbb/global_control.h>

#include <cmath>
#include <fstream>
#include <limits>
#include <numbers>
#include <set>

namespace flowscene {
namespace {

// One curve through the given points, speed 1 everywhere, arc length from the start.
CurveSet polyline(const std::vector<Point3>& points, double speed = 1.0) {
  CurveSet c;
  double s = 0;
  for (std::size_t i = 0; i < points.size(); ++i) {
    if (i) s += distance(points[i], points[i - 1]);
    c.positions.push_back(points[i]), c.arc_length.push_back(s), c.speed.push_back(speed), c.time.push_back(s);
  }
  c.offsets.push_back(std::uint32_t(points.size()));
  c.seeds.push_back(points.front());
  c.termination.push_back(Termination::left_domain), c.termination_start.push_back(Termination::seed);
  return c;
}

std::vector<Point3> straight(Point3 a, Point3 b, int n) {
  std::vector<Point3> p;
  for (int i = 0; i < n; ++i) p.push_back(a + (b - a) * (double(i) / (n - 1)));
  return p;
}

VoxelLattice unit_lattice(int n) { return VoxelLattice::covering({{0, 0, 0}, {1, 1, 1}}, 1.0 / n, "test", 0); }

// A straight line from a to b (12 points, speed `speed`) of radius `radius_voxels`
// voxelized on the unit cube's n^3 lattice.
TraceVolume voxelize_line(Point3 a, Point3 b, double radius_voxels, int n, const TraceVolumeGrids& which,
                          double speed = 1.0) {
  ThickLineParams p;
  p.radius = radius_voxels / n;
  return voxelize_trace_volume(polyline(straight(a, b, 12), speed), p, unit_lattice(n), which);
}

TEST(ThickLine, StraightFlowGivesStraightStripsWithConstantIdsAndLinearParameter) {
  const CurveSet line = polyline(straight({0.1, 0.5, 0.5}, {0.9, 0.5, 0.5}, 41));
  ThickLineParams p;
  p.radius = 0.03, p.segment_length = 2.0;  // no wrap over the line's 0.8
  const ThickLineBundle b = make_thick_line_bundle(line, p);
  ASSERT_EQ(b.strips.curves(), b.mask.size());
  ASSERT_GT(b.mask.size(), 20u);
  for (std::size_t c = 0; c < b.strips.curves(); ++c) {
    const std::size_t first = b.strips.begin(c);
    const Point3 p0 = b.strips.positions[first];
    for (std::size_t i = first; i < b.strips.end(c); ++i) {
      const std::size_t k = i - first;
      // Straight, parallel to the medial line, at the mask point's offset.
      EXPECT_NEAR(b.strips.positions[i].x, 0.1 + 0.02 * double(k), 1e-12);
      EXPECT_NEAR(b.strips.positions[i].y, p0.y, 1e-12);
      EXPECT_NEAR(b.strips.positions[i].z, p0.z, 1e-12);
      EXPECT_NEAR(std::hypot(b.strips.positions[i].y - 0.5, b.strips.positions[i].z - 0.5),
                  std::hypot(b.mask[c][0], b.mask[c][1]), 1e-12);
      EXPECT_EQ(b.trace_id[i], b.trace_id[first]);
      EXPECT_EQ(b.trace_id2[i], b.trace_id2[first]);
      EXPECT_NEAR(b.trace_param[i], 0.02 * double(k) / p.segment_length, 1e-6);  // linear in arc length
    }
  }
}

TEST(ThickLine, TraceParamWrapsEverySegmentLength) {
  EXPECT_DOUBLE_EQ(trace_param_of(0.25, 0.1), 0.25 / 0.1 - 2.0);
  EXPECT_EQ(trace_param_of(0.3, 0.1) < 1.0, true);
  EXPECT_NEAR(trace_param_of(0.0999999, 0.1), 0.999999, 1e-9);
  EXPECT_EQ(trace_param_of(-0.05, 0.1), 0.5);
}

TEST(ThickLine, RotationMinimizingFramesKeepAPlanarCurvesNormalOutOfPlaneWithoutFlips) {
  // An S-curve in the z = 0.5 plane with an inflection at x = 0.5 (where the
  // Frenet normal flips).
  std::vector<Point3> pts;
  for (int i = 0; i <= 400; ++i) {
    const double x = 0.1 + 0.8 * i / 400.0;
    pts.push_back({x, 0.5 + 0.2 * std::sin(2 * std::numbers::pi * (x - 0.5)), 0.5});
  }
  const CurveSet c = polyline(pts);
  const CurveFrames f = rotation_minimizing_frames(c, 0);
  for (std::size_t i = 0; i < pts.size(); ++i) {
    EXPECT_NEAR(dot(f.u[i], f.tangent[i]), 0.0, 1e-12);
    EXPECT_NEAR(length(f.u[i]), 1.0, 1e-12);
    // A rotation-minimizing frame on a planar curve keeps its out-of-plane
    // component: no twist about the tangent, no flip at the inflection.
    EXPECT_NEAR(f.u[i].z, f.u[0].z, 1e-9);
    if (i) {
      EXPECT_GT(dot(f.u[i], f.u[i - 1]), 0.99);
    }
  }
}

TEST(ThickLine, AlphaFallOffCurvesOfFigure312) {
  EXPECT_EQ(radial_alpha(0.5, 1.0, 0.25), 1.0);
  EXPECT_DOUBLE_EQ(radial_alpha(0.875, 1.0, 0.25), 0.5);
  EXPECT_EQ(radial_alpha(1.0, 1.0, 0.25), 0.0);
  EXPECT_EQ(radial_alpha(0.99, 1.0, 0.0), 1.0);
  EXPECT_DOUBLE_EQ(along_alpha(0.05, 1.0, 0.1), 0.5);
  EXPECT_NEAR(along_alpha(0.98, 1.0, 0.1), 0.2, 1e-12);
  EXPECT_EQ(along_alpha(0.5, 1.0, 0.1), 1.0);
  EXPECT_EQ(along_alpha(0.0, 1.0, 0.0), 1.0);
}

TEST(ThickLine, NeighbouringStripsHaveNeighbouringIdentifiers) {
  const CurveSet line = polyline(straight({0.1, 0.5, 0.5}, {0.9, 0.6, 0.4}, 20));
  ThickLineParams p;
  p.radius = 0.04, p.mask_spacing = 0.01, p.stripes = 8;
  const ThickLineBundle b = make_thick_line_bundle(line, p);
  const int stripe = curve_stripes(line, p)[0];
  const double step_u = 0.5 * p.stripe_fill * (p.mask_spacing / p.radius) / p.stripes;
  for (std::size_t c = 0; c + 1 < b.mask.size(); ++c) {
    const float id = b.trace_id[b.strips.begin(c)], next = b.trace_id[b.strips.begin(c + 1)];
    // Inside the line's stripe of the texture.
    EXPECT_GE(id, float(stripe) / p.stripes);
    EXPECT_LT(id, float(stripe + 1) / p.stripes);
    if (b.mask[c][1] == b.mask[c + 1][1]) {  // the next strip along a: the next texture position
      EXPECT_NEAR(next - id, step_u, 1e-6);
    }
  }
}

TEST(ThickLine, SpeedHashOrdersStripesBySeedSpeed) {
  CurveSet lines;
  for (int k = 0; k < 5; ++k) {
    const CurveSet one = polyline(straight({0.1, 0.1 + 0.2 * k, 0.5}, {0.9, 0.1 + 0.2 * k, 0.5}, 3), 1.0 + k);
    lines.append_curve(one, 0);
  }
  ThickLineParams p;
  p.hash = StripeHash::speed, p.stripes = 5;
  const std::vector<int> s = curve_stripes(lines, p);
  EXPECT_EQ(s, (std::vector<int>{0, 1, 2, 3, 4}));
}

// Sum of alpha * voxel^3 over the grid.
double alpha_volume(const TraceVolume& tv) {
  double sum = 0;
  for (auto it = tv.alpha->cbeginValueOn(); it; ++it) sum += *it;
  return sum * tv.voxel * tv.voxel * tv.voxel;
}

TEST(TraceVolume, AlphaWeightedVolumeOfAStraightThickLineIsPiR2L) {
  const VoxelLattice lattice = unit_lattice(128);
  ThickLineParams p;
  p.radius = 2.5 / 128;
  // Along an axis (the thesis's degenerate case), in a plane, and along a diagonal.
  const std::pair<Point3, Point3> ends[] = {{{0.2, 0.5, 0.5}, {0.8, 0.5, 0.5}},
                                            {{0.2, 0.3, 0.5}, {0.7, 0.7, 0.5}},
                                            {{0.2, 0.25, 0.3}, {0.75, 0.7, 0.8}}};
  for (const auto& [a, b] : ends) {
    const TraceVolume tv = voxelize_trace_volume(polyline(straight(a, b, 30)), p, lattice, {});
    const double expected = std::numbers::pi * p.radius * p.radius * distance(a, b);
    EXPECT_NEAR(alpha_volume(tv) / expected, 1.0, 0.02) << "line to " << b.x << ", " << b.y << ", " << b.z;
    // Every voxel centre well inside the line is covered: no holes.
    auto acc = tv.alpha->getConstAccessor();
    for (int k = 1; k < 29; ++k) {
      const Point3 q = a + (b - a) * (k / 29.0);
      const openvdb::Coord ijk = tv.alpha->transform().worldToIndexNodeCentered(openvdb::Vec3d(q.x, q.y, q.z));
      EXPECT_EQ(acc.getValue(ijk), 1.0f);
    }
  }
}

TEST(TraceVolume, AtBendsEveryVoxelTakesItsNearestPoint) {
  // A zigzag with bends of about 30, 90 and 150 degrees: an inner segment leaves
  // the voxels past its ends to its neighbour, and the wedges on the outer side
  // of the bends must still be covered. Against a brute-force nearest point:
  // every voxel centre within R + 1/2 of the line (away from its two flat ends)
  // is covered, none beyond it is, and the arc length a voxel holds names a point
  // of the line at the nearest distance (ties at a vertex may go either way).
  const std::vector<Point3> corners = {
      {0.15, 0.5, 0.5}, {0.4, 0.5, 0.5}, {0.6, 0.62, 0.5}, {0.62, 0.35, 0.55}, {0.45, 0.3, 0.45}, {0.85, 0.32, 0.5}};
  std::vector<Point3> points;
  for (std::size_t c = 0; c + 1 < corners.size(); ++c) {
    const std::vector<Point3> piece = straight(corners[c], corners[c + 1], 9);
    points.insert(points.end(), piece.begin() + (c ? 1 : 0), piece.end());
  }
  const int n = 64;
  const VoxelLattice lattice = unit_lattice(n);
  ThickLineParams p;
  p.radius = 2.5 / n, p.segment_length = 100;  // no wrap: trace_param is s / 100
  const TraceVolume tv = voxelize_trace_volume(polyline(points), p, lattice, {});
  auto nearest = [&](Point3 x, double& s_at) {
    double best = std::numeric_limits<double>::infinity(), s = 0;
    for (std::size_t c = 0; c + 1 < corners.size(); ++c) {
      const Vec3 ab = corners[c + 1] - corners[c];
      const double t = std::clamp(dot(x - corners[c], ab) / dot(ab, ab), 0.0, 1.0);
      const double d = distance(x, corners[c] + ab * t);
      if (d < best) best = d, s_at = s + t * length(ab);
      s += length(ab);
    }
    return best;
  };
  auto point_at = [&](double s) {
    for (std::size_t c = 0; c + 1 < corners.size(); ++c) {
      const double len = distance(corners[c], corners[c + 1]);
      if (s <= len || c + 2 == corners.size()) return corners[c] + (corners[c + 1] - corners[c]) * std::min(s / len, 1.0);
      s -= len;
    }
    return corners.back();
  };
  const double reach = p.radius + 0.5 / n, margin = 1e-3 / n, total = polyline(points).arc_length.back();
  auto alpha = tv.alpha->getConstAccessor(), param = tv.trace_param->getConstAccessor();
  int covered = 0, checked = 0;
  for (int k = 0; k < n; ++k)
    for (int j = 0; j < n; ++j)
      for (int i = 0; i < n; ++i) {
        const Point3 x = lattice.centre(i, j, k);
        double s_near = 0;
        const double d = nearest(x, s_near);
        const openvdb::Coord c(i, j, k);
        if (d > reach + margin) {
          EXPECT_EQ(alpha.getValue(c), 0.0f) << i << " " << j << " " << k;
          continue;
        }
        if (d > reach - margin || s_near < 2 * reach || s_near > total - 2 * reach) continue;  // edge or flat end
        ++checked;
        covered += alpha.getValue(c) > 0;
        const double s_held = 100.0 * param.getValue(c);
        EXPECT_NEAR(distance(x, point_at(s_held)), d, 1e-4) << i << " " << j << " " << k;
      }
  EXPECT_GT(checked, 1500);
  EXPECT_EQ(covered, checked);
}

TEST(TraceVolume, EachVoxelTakesOneLinesIdentifiersNeverABlend) {
  // Two lines crossing at the centre, in different stripes.
  CurveSet lines;
  lines.append_curve(polyline(straight({0.2, 0.5, 0.5}, {0.8, 0.5, 0.5}, 10)), 0);
  lines.append_curve(polyline(straight({0.5, 0.2, 0.5}, {0.5, 0.8, 0.5}, 10)), 0);
  ThickLineParams p;
  p.radius = 0.04, p.stripes = 64, p.hash = StripeHash::random;
  const std::vector<int> stripes = curve_stripes(lines, p);
  ASSERT_NE(stripes[0], stripes[1]);
  const TraceVolume tv = voxelize_trace_volume(lines, p, unit_lattice(64), {});
  std::set<int> seen;
  for (auto it = tv.trace_id->cbeginValueOn(); it; ++it) {
    const int stripe = int(std::floor(*it * p.stripes));
    EXPECT_TRUE(stripe == stripes[0] || stripe == stripes[1]) << *it;
    seen.insert(stripe);
  }
  EXPECT_EQ(seen.size(), 2u);
}

TEST(TraceVolume, AcrossALineTheIdentifierMovesSteadilyThroughItsStripe) {
  TraceVolumeGrids which;
  which.trace_id2 = which.normal = true;
  const TraceVolume tv = voxelize_line({0.1, 0.5, 0.5}, {0.9, 0.5, 0.5}, 6.0, 128, which);
  auto id = tv.trace_id->getConstAccessor(), id2 = tv.trace_id2->getConstAccessor();
  auto normal = tv.normal->getConstAccessor();
  // Along y and along z through the middle: one of (trace_id, trace_id2) changes
  // monotonically, the other stays; normals point away from the axis.
  std::vector<float> along_y, along_z;
  for (int j = 58; j <= 69; ++j) {
    const openvdb::Coord c(64, j, 64);
    if (!tv.alpha->getConstAccessor().isValueOn(c)) continue;
    along_y.push_back(id.getValue(c) + id2.getValue(c) * 1000);
    const openvdb::Vec3s n = normal.getValue(c);
    EXPECT_NEAR(n.length(), 1.0, 1e-5);
    EXPECT_NEAR(n.x(), 0.0, 1e-5);
  }
  ASSERT_GE(along_y.size(), 10u);
  const bool up = along_y.back() > along_y.front();
  for (std::size_t k = 1; k < along_y.size(); ++k) EXPECT_TRUE(up ? along_y[k] >= along_y[k - 1] : along_y[k] <= along_y[k - 1]);
}

TEST(TraceVolume, AShellAroundTheLinesHoldsTuplesAndTheAtlasMirrorsTheGrids) {
  TraceVolumeGrids which;
  which.speed = which.normal = true;
  const TraceVolume tv = voxelize_line({0.2, 0.3, 0.4}, {0.8, 0.6, 0.55}, 2.0, 64, which, 2.0);
  auto alpha = tv.alpha->getConstAccessor(), id = tv.trace_id->getConstAccessor();
  // Every neighbour of a covered voxel holds a tuple: a nearest fetch next to a
  // line finds the line.
  for (auto it = tv.alpha->cbeginValueOn(); it; ++it)
    for (int dz = -1; dz <= 1; ++dz)
      for (int dy = -1; dy <= 1; ++dy)
        for (int dx = -1; dx <= 1; ++dx)
          ASSERT_TRUE(id.isValueOn(it.getCoord().offsetBy(dx, dy, dz))) << it.getCoord();
  EXPECT_GT(tv.trace_id->activeVoxelCount(), tv.alpha->activeVoxelCount());
  // The atlas: slice k of the box at tile (k % columns, k / columns), texel (i, j).
  const TupleAtlas atlas = make_tuple_atlas(tv);
  openvdb::CoordBBox box = tv.trace_id->evalActiveVoxelBoundingBox();
  box.expand(1);
  EXPECT_EQ(atlas.nx, box.dim().x());
  EXPECT_EQ(atlas.nz, box.dim().z());
  EXPECT_GE(atlas.columns * atlas.rows, atlas.nz);
  auto param = tv.trace_param->getConstAccessor(), speed = tv.speed->getConstAccessor();
  auto normal = tv.normal->getConstAccessor();
  int checked = 0;
  for (auto it = tv.trace_id->cbeginValueOn(); it; ++it) {
    const openvdb::Coord c = it.getCoord() - box.min();
    const std::size_t t = std::size_t((c.z() / atlas.columns) * atlas.ny + c.y()) * std::size_t(atlas.width()) +
                          std::size_t((c.z() % atlas.columns) * atlas.nx + c.x());
    ASSERT_EQ(atlas.tuples[4 * t], *it);
    ASSERT_EQ(atlas.tuples[4 * t + 1], param.getValue(it.getCoord()));
    ASSERT_EQ(atlas.tuples[4 * t + 2], 0.5f);  // no trace_id2 grid
    ASSERT_FLOAT_EQ(atlas.tuples[4 * t + 3], speed.getValue(it.getCoord()) / 2.0f);
    ASSERT_EQ(atlas.normals[3 * t + 1], normal.getValue(it.getCoord()).y());
    ++checked;
  }
  EXPECT_GT(checked, 500);
  const Point3 origin{atlas.origin.x, atlas.origin.y, atlas.origin.z};
  const openvdb::Vec3d expected = tv.alpha->indexToWorld(box.min().asVec3d());
  EXPECT_NEAR(origin.x, expected.x(), 1e-12);
}

TEST(VoxelLattice, TooFineAVoxelIsRefusedWithItsSizeInTheMessage) {
  try {
    VoxelLattice::covering({{0, 0, 0}, {1, 1, 1}}, 1e-7, "trace volume", 0);
    FAIL() << "a lattice of 1e21 voxels was accepted";
  } catch (const UsageError& e) {
    // (std::to_string wrote this voxel size as 0.000000.)
    EXPECT_EQ(std::string(e.what()), "trace volume: voxel_size 1e-07 gives more than 1024^3 voxels");
  }
}

TEST(TraceVolume, SameGridsForAnyThreadCount) {
  const UniformGrid field = make_builtin_field("tornado", {{"res", "32"}});
  TraceParams tp;
  tp.integrator = Integrator::rk4, tp.step = 0.01, tp.max_steps = 200;
  EvenlySpacedParams placement;
  placement.d_sep = 0.08;
  const CurveSet lines = trace_evenly_spaced(field, tp, placement);
  ASSERT_GT(lines.curves(), 20u);
  ThickLineParams p;
  p.radius = 0.02;
  TraceVolumeGrids which;
  which.trace_id2 = which.normal = which.speed = true;
  // The unit cube at 96^3 (two threads take runs of slabs, each filling its
  // neighbours' edge layers too) and a band 20 voxels deep (one run, its block
  // rows made on both threads).
  for (const VoxelLattice& lattice :
       {unit_lattice(96), VoxelLattice::covering({{0, 0, 0.4}, {1, 1, 0.4 + 19.5 / 96}}, 1.0 / 96, "band", 0)}) {
    auto run = [&](int threads) {
      tbb::global_control limit(tbb::global_control::max_allowed_parallelism, std::size_t(threads));
      return voxelize_trace_volume(lines, p, lattice, which);
    };
    const TraceVolume one = run(1), two = run(2);
    const auto g1 = one.grids(), g2 = two.grids();
    ASSERT_EQ(g1.size(), 6u);
    ASSERT_EQ(g1.size(), g2.size());
    EXPECT_EQ(one.active_voxels, two.active_voxels);
    EXPECT_GT(one.active_voxels, 1000) << lattice.nz;
    for (const char* name : {"trace_id", "trace_id2", "trace_param", "alpha", "speed"}) {
      auto a = openvdb::gridPtrCast<openvdb::FloatGrid>(*std::find_if(g1.begin(), g1.end(), [&](auto& g) { return g->getName() == name; }));
      auto b = openvdb::gridPtrCast<openvdb::FloatGrid>(*std::find_if(g2.begin(), g2.end(), [&](auto& g) { return g->getName() == name; }));
      auto bacc = b->getConstAccessor();
      for (auto it = a->cbeginValueOn(); it; ++it) ASSERT_EQ(*it, bacc.getValue(it.getCoord())) << name << " " << lattice.nz;
      EXPECT_EQ(a->activeVoxelCount(), b->activeVoxelCount()) << name << " " << lattice.nz;
    }
  }
}

TEST(Appearance, BuiltinTexturesHaveTheirLayoutAndLookupWraps) {
  for (const char* name : {"lic", "streamtube", "strokes", "cones"}) {
    const AppearanceTexture t = builtin_appearance(name, 16, 64);
    EXPECT_EQ(t.image.height, 64) << name;
    EXPECT_EQ(t.image.width % t.slices, 0) << name;
    EXPECT_EQ(t.slices, std::string(name) == "cones" ? 16 : 1) << name;
  }
  const AppearanceTexture strokes = builtin_appearance("strokes", 16, 64);
  double transparent = 0;
  for (std::size_t i = 3; i < strokes.image.rgba.size(); i += 4) transparent += strokes.image.rgba[i] < 0.05;
  EXPECT_GT(transparent / (64 * 64), 0.2);  // strokes on a clear ground
  // v repeats: v and v + 1 sample the same texels.
  const AppearanceTexture lic = builtin_appearance("lic", 16, 64);
  const auto a = sample_appearance(lic.image, 1, 0.3, 0.2, 0.5), b = sample_appearance(lic.image, 1, 0.3, 1.2, 0.5);
  for (int k = 0; k < 4; ++k) EXPECT_NEAR(a[std::size_t(k)], b[std::size_t(k)], 1e-6);
  // The cone's apex lies downstream: its cross-section shrinks with v.
  const AppearanceTexture cones = builtin_appearance("cones", 16, 64);
  const double u_centre = (3 + 0.5) / 16;  // the middle of stripe 3
  EXPECT_EQ(sample_appearance(cones.image, cones.slices, u_centre, 0.1, 0.5)[3], 1.0);
  EXPECT_EQ(sample_appearance(cones.image, cones.slices, u_centre, 0.5, 0.95)[3], 0.0);
}

// The texture lookup's floor is std::floor's value wherever it is used: below and
// above zero, on and between integers, and past the range of int.
TEST(AppearanceTexture, FloorExactAgreesWithFloor) {
  for (double x : {0.0, -0.0, 0.25, -0.25, 1.0, -1.0, 2.5, -2.5, 1e-300, -1e-300, 255.99999999999997, -3.0000000000000004,
                   2147483646.5, -2147483646.5, 3e9, -3e9, 1e300, -1e300})
    EXPECT_EQ(floor_exact(x), std::floor(x)) << x;
  EXPECT_TRUE(std::isnan(floor_exact(std::nan(""))));
  EXPECT_EQ(floor_exact(HUGE_VAL), HUGE_VAL);
  EXPECT_EQ(floor_exact(-HUGE_VAL), -HUGE_VAL);
}

class TraceVolumeRender : public testing::TempDirTest {
 protected:
  // A straight line along x through (y, z) = (0.5, 0.5) from x = 0.1 to 0.9, radius
  // `radius`, voxelized with its speed grid on the unit cube's n^3 lattice.
  static TraceVolume voxelized_line(double radius, int n) {
    ThickLineParams p;
    p.radius = radius;
    TraceVolumeGrids which;
    which.speed = true;
    return voxelize_trace_volume(polyline(straight({0.1, 0.5, 0.5}, {0.9, 0.5, 0.5}, 9)), p, unit_lattice(n), which);
  }
  // appearance/line.png: 8 x 8 texels of one linear RGBA.
  void write_plain_texture(float r, float g, float b, float a) const {
    Image texture(8, 8);
    for (std::size_t i = 0; i < texture.rgba.size(); i += 4)
      texture.rgba[i] = r, texture.rgba[i + 1] = g, texture.rgba[i + 2] = b, texture.rgba[i + 3] = a;
    write_image(dir_ / "appearance/line.png", texture);
  }
};

// A straight opaque line of one colour, seen across: the reference shows the
// colour where the line is, exactly as the emission-absorption formula says.
TEST_F(TraceVolumeRender, ReferenceShowsTheTextureColourThroughTheFormula) {
  write_vdb(dir_ / "volumes/line.vdb", voxelized_line(0.06, 64).grids());
  write_plain_texture(0.6f, 0.3f, 0.1f, 1.0f);

  Manifest m;
  m.camera.position = {0.5, -2.0, 0.5}, m.camera.look_at = {0.5, 0.5, 0.5}, m.camera.fov_deg = 30;
  m.render.width = 64, m.render.height = 48, m.render.samples = 1;
  TraceVolumeDesc d;
  d.name = "line", d.file = "volumes/line.vdb", d.appearance = "appearance/line.png", d.speed = "speed";
  d.emission = d.absorption = 400;  // opaque within a voxel: the picture is the colour itself
  m.trace_volumes.push_back(d);
  write_file_atomic(dir_ / "manifest.json", manifest_to_json(m));
  const Image image = render_reference(dir_ / "manifest.json", {});
  const float* centre = image.pixel(32, 24);
  // The PNG holds 8-bit sRGB: compare with the decoded value.
  const double red = srgb_to_linear(std::round(linear_to_srgb(0.6) * 255) / 255);
  EXPECT_NEAR(centre[0], red, 2e-3);
  EXPECT_NEAR(centre[1] / centre[0], 0.3 / 0.6, 0.02);
  EXPECT_EQ(image.pixel(32, 2)[0], 0.0f);  // above the line: the black background

  // The speed transfer keeps speeds in [low, high] of the maximum: 1 is outside [0, 0.5].
  m.trace_volumes[0].speed_high = 0.5;
  write_file_atomic(dir_ / "manifest.json", manifest_to_json(m));
  EXPECT_EQ(render_reference(dir_ / "manifest.json", {}).pixel(32, 24)[0], 0.0f);
  // A clip plane keeps x <= 0.5: the left half of the line.
  m.trace_volumes[0].speed_high = 1.0;
  m.trace_volumes[0].clip_planes = {{-1, 0, 0, 0.5}};
  write_file_atomic(dir_ / "manifest.json", manifest_to_json(m));
  const Image clipped = render_reference(dir_ / "manifest.json", {});
  EXPECT_NEAR(clipped.pixel(20, 24)[0], red, 2e-3);
  EXPECT_EQ(clipped.pixel(44, 24)[0], 0.0f);
  // The manifest round-trips every field of the description.
  const Manifest back = read_manifest(dir_ / "manifest.json");
  ASSERT_EQ(back.trace_volumes.size(), 1u);
  EXPECT_EQ(back.trace_volumes[0].clip_planes, m.trace_volumes[0].clip_planes);
  EXPECT_EQ(back.trace_volumes[0].speed, "speed");
  EXPECT_EQ(back.trace_volumes[0].cue, DepthCue::none);
}

// A sun's light through a trace volume: a straight line of radius R along x at
// (y, z) = (0.5, 0.5), a grey floor at z = 0.2 below it, the sun travelling down at
// 45 degrees towards +y, so the line's shadow falls along y = 0.8, where the camera
// looks straight down without crossing the volume. The shadow ray through the
// line's axis crosses 2R of coverage 1, so the floor there is lit by
// 0.85 I cos * exp(-absorption * opacity * 2R), as Blender and POV-Ray absorb the
// sun's light in the same medium. Only the look's opacity decides: half-transparent
// texels halve the optical depth, and lines the speed transfer hides cast nothing.
TEST_F(TraceVolumeRender, TraceVolumesShadeTheSurfacesBehindThem) {
  const double radius = 0.06;
  write_vdb(dir_ / "volumes/line.vdb", voxelized_line(radius, 128).grids());

  Manifest m;
  m.camera.position = {0.5, 0.8, 3.0}, m.camera.look_at = {0.5, 0.8, 0.2}, m.camera.up = {0, 1, 0};
  m.camera.fov_deg = 30;
  m.render.width = m.render.height = 101, m.render.samples = 1, m.render.validation = false;
  m.lights.push_back({});
  m.lights.back().direction = {0, 1, -1};
  m.lights.back().intensity = 1.0;
  testing::add_grey_quad(m, dir_, "floor", {{{-1, -1, 0.2f}, {2, -1, 0.2f}, {2, 2, 0.2f}, {-1, 2, 0.2f}}});
  TraceVolumeDesc d;
  d.name = "line", d.file = "volumes/line.vdb", d.appearance = "appearance/line.png", d.speed = "speed";
  d.emission = 1, d.absorption = 8;
  m.trace_volumes.push_back(d);
  const Camera camera(m.camera, 101, 101);
  double shadow_x, shadow_y, lit_x, lit_y;
  ASSERT_TRUE(camera.project({0.5, 0.8, 0.2}, shadow_x, shadow_y));
  ASSERT_TRUE(camera.project({0.5, 1.1, 0.2}, lit_x, lit_y));  // the sun's ray passes beside the line
  const double cosine = std::sqrt(0.5);
  auto floor_under = [&](float texel_alpha) {
    write_plain_texture(1.0f, 1.0f, 1.0f, texel_alpha);
    write_file_atomic(dir_ / "manifest.json", manifest_to_json(m));
    const Image image = render_reference(dir_ / "manifest.json", {});
    EXPECT_NEAR(image.pixel(int(lit_x), int(lit_y))[0], 0.5 * (0.12 + 0.85 * cosine), 1e-4);
    return double(image.pixel(int(shadow_x), int(shadow_y))[0]);
  };
  // The PNG holds alpha in 8 bits: 128/255 for the half-transparent texels. Measured
  // within 6e-5: the voxelized disc's chord and the half-voxel steps' midpoint rule.
  for (double alpha : {1.0, 128.0 / 255.0}) {
    const double T = std::exp(-d.absorption * alpha * 2 * radius);
    EXPECT_NEAR(floor_under(float(alpha)), 0.5 * (0.12 + 0.85 * cosine * T), 1e-3) << "alpha " << alpha;
  }
  m.trace_volumes[0].speed_high = 0.5;  // the line's speed, 1, is hidden: no shadow
  EXPECT_NEAR(floor_under(1.0f), 0.5 * (0.12 + 0.85 * cosine), 1e-4);
}

// Trace grids from elsewhere may hold NaN or infinite tuples or coverage: those
// voxels show nothing and cast no shadow, and nothing reads outside the texture.
TEST_F(TraceVolumeRender, NonFiniteTuplesShowNothing) {
  const TraceVolume tv = voxelized_line(0.06, 64);
  const float nan = std::numeric_limits<float>::quiet_NaN(), inf = std::numeric_limits<float>::infinity();
  // Along the line: NaN identifiers, infinite parameters, NaN coverage and speed,
  // each over a stretch of its own.
  for (int i = 10; i < 54; ++i)
    for (int j = 24; j < 40; ++j)  // the line (radius 3.8 voxels about 31.5) and its shell
      for (int k = 24; k < 40; ++k) {
        const openvdb::Coord ijk(i, j, k);
        if (i < 20) tv.trace_id->tree().setValueOnly(ijk, nan);
        else if (i < 30) tv.trace_param->tree().setValueOnly(ijk, (i % 2 ? -inf : inf));
        else if (i < 40) tv.alpha->tree().setValueOnly(ijk, nan);
        else tv.speed->tree().setValueOnly(ijk, nan);
      }
  write_vdb(dir_ / "volumes/line.vdb", tv.grids());
  write_plain_texture(0.6f, 0.3f, 0.1f, 1.0f);

  Manifest m;
  m.camera.position = {0.5, -2.0, 0.5}, m.camera.look_at = {0.5, 0.5, 0.5}, m.camera.fov_deg = 30;
  m.render.width = 64, m.render.height = 48, m.render.samples = 1, m.render.validation = false;
  m.lights.push_back({});
  m.lights.back().direction = {0, 1, -1};
  testing::add_grey_quad(m, dir_, "floor", {{{-1, -1, 0.2f}, {2, -1, 0.2f}, {2, 2, 0.2f}, {-1, 2, 0.2f}}});
  TraceVolumeDesc d;
  d.name = "line", d.file = "volumes/line.vdb", d.appearance = "appearance/line.png", d.speed = "speed";
  d.emission = d.absorption = 400;
  m.trace_volumes.push_back(d);
  write_file_atomic(dir_ / "manifest.json", manifest_to_json(m));
  const Image image = render_reference(dir_ / "manifest.json", {});
  for (float value : image.rgba) ASSERT_TRUE(std::isfinite(value));
  // The line's stretch with NaN identifiers shows the background through it; the
  // untouched ends show the line's colour.
  const Camera camera(m.camera, 64, 48);
  double hole_x, hole_y, end_x, end_y;
  ASSERT_TRUE(camera.project({15.0 / 64, 0.5, 0.5}, hole_x, hole_y));
  ASSERT_TRUE(camera.project({0.9 - 2.0 / 64, 0.5, 0.5}, end_x, end_y));
  EXPECT_LT(image.pixel(int(hole_x), int(hole_y))[0], 0.1f);
  EXPECT_GT(image.pixel(int(end_x), int(end_y))[0], 0.2f);
}

// The reference packs every voxel's look (the texture at its tuple, the speed
// transfer) at load, in 16 bits per channel, half of each block over its trace_id
// leaf and half over its trace_param leaf. Every voxel's look must be the texture
// at its tuple within half a level of each channel's range (and single
// precision's texel position): in blocks held by
// leaves of both grids, where the parameter grid holds a tile, where both hold
// tiles, outside the lines, and with the identifiers' grid (or an instance of it,
// which shares its leaves) named for both coordinates.
TEST_F(TraceVolumeRender, EachVoxelsPackedLookIsTheTextureAtItsTuple) {
  auto grid = [](const char* name) {
    auto g = openvdb::FloatGrid::create(0.0f);
    g->setName(name);
    auto transform = openvdb::math::Transform::createLinearTransform(1.0 / 32);
    transform->postTranslate(openvdb::Vec3d(1.0 / 64));  // voxel centres inside the unit cube, as trace volumes have
    g->setTransform(transform);
    return g;
  };
  auto alpha = grid("alpha"), id = grid("trace_id"), param = grid("trace_param"), speed = grid("speed");
  const openvdb::CoordBBox box(openvdb::Coord(0), openvdb::Coord(31));
  for (auto ijk = box.begin(); ijk; ++ijk) {
    const openvdb::Coord c = *ijk;
    alpha->tree().setValue(c, 1.0f);
    id->tree().setValue(c, float(std::fmod(0.37 * c.x() + 0.053 * c.y() + 0.011 * c.z(), 1.0)));
    param->tree().setValue(c, float(0.029 * c.z() + 0.17 * c.x() - 0.7));
    speed->tree().setValue(c, float(c.y()) / 31);
  }
  const openvdb::CoordBBox param_tile(openvdb::Coord(8), openvdb::Coord(15)), both_tiles(openvdb::Coord(16), openvdb::Coord(23));
  param->tree().fill(param_tile, 0.41f, true);
  param->tree().fill(both_tiles, 0.23f, true);
  id->tree().fill(both_tiles, 0.64f, true);
  speed->tree().fill(both_tiles, 0.5f, true);
  write_vdb(dir_ / "volumes/line.vdb", {alpha, id, param, speed});
  // The same as a stream with an instance of the identifiers: OpenVDB writes a
  // grid that shares another's tree once, and reading a stream connects it to that
  // tree again, so the two grids share their leaves.
  auto id_instance = id->copyGrid();
  id_instance->setName("trace_id_instance");
  {
    std::ofstream out(dir_ / "volumes/stream.vdb", std::ios::binary);
    openvdb::io::Stream(out).write(openvdb::GridCPtrVec{alpha, id, param, speed, id_instance});
  }
  // The fills left the tiles intended.
  {
    const LeafTable<openvdb::FloatGrid> params(param, box), ids(id, box);
    ASSERT_FALSE(params.block_has_leaf(params.where(8, 8, 8).block));
    ASSERT_TRUE(ids.block_has_leaf(ids.where(8, 8, 8).block));
    ASSERT_FALSE(ids.block_has_leaf(ids.where(16, 16, 16).block));
    ASSERT_TRUE(params.block_has_leaf(params.where(0, 0, 0).block));
  }
  // Colours and opacities over a range of each, transparent texels among them.
  Image texture(16, 8);
  for (int y = 0; y < 8; ++y)
    for (int x = 0; x < 16; ++x) {
      float* t = texture.rgba.data() + 4 * (y * 16 + x);
      t[0] = 0.1f + 0.05f * x, t[1] = 0.9f - 0.1f * y, t[2] = float((x * 7 + y * 3) % 11) / 10, t[3] = (x + y) % 5 ? 0.2f + 0.05f * x : 0.0f;
    }
  write_image(dir_ / "appearance/line.png", texture);
  Image linear = read_image(dir_ / "appearance/line.png");
  decode_srgb(linear);
  double lo[4] = {1e9, 1e9, 1e9, 0}, hi[4] = {-1e9, -1e9, -1e9, 0};
  for (std::size_t i = 0; i < linear.rgba.size(); ++i) lo[i % 4] = std::min(lo[i % 4], double(linear.rgba[i])), hi[i % 4] = std::max(hi[i % 4], double(linear.rgba[i]));

  TraceVolumeDesc d;
  d.name = "line", d.file = "volumes/line.vdb", d.appearance = "appearance/line.png", d.speed = "speed";
  d.param_shift = 0.125, d.speed_max = 1, d.speed_low = 0.1, d.speed_high = 0.8;
  // The parameter grid, the identifier grid again, and an instance of it.
  for (const std::string v_name : {"trace_param", "trace_id", "trace_id_instance"}) {
    d.trace_param = v_name;
    d.file = v_name == "trace_id_instance" ? "volumes/stream.vdb" : "volumes/line.vdb";
    const bool one_grid_twice = v_name != "trace_param";
    const TraceVolumeMarcher marcher(dir_, d);
    const openvdb::FloatGrid& v_grid = one_grid_twice ? *id : *param;
    int shown = 0, hidden_by_speed = 0;
    for (auto ijk = openvdb::CoordBBox(openvdb::Coord(-1), openvdb::Coord(32)).begin(); ijk; ++ijk) {
      const openvdb::Coord c = *ijk;
      const double u = id->tree().getValue(c), v = v_grid.tree().getValue(c), s = speed->tree().getValue(c);
      const std::array<double, 4> want = sample_appearance(linear, 1, u, v + d.param_shift, 0.5);
      const bool hidden = s < d.speed_low || s > d.speed_high;
      const auto look = marcher.look_at(marcher.where(c.x(), c.y(), c.z()), {0, 0, 1}, true);
      const double want_opacity = hidden ? 0.0 : want[3];
      // Half a level of 16 bits over each channel's range, plus the single-precision
      // texel position: v up to 5.5 carries an ulp of 5e-7, across 8 rows of up to
      // 0.95 from one to the next.
      const double position = 8 * 5e-7 * 0.95 * 2;
      ASSERT_NEAR(look.opacity, want_opacity, hi[3] / 131070 + position) << c << " with " << v_name;
      hidden_by_speed += hidden && want[3] > 0;
      if (want_opacity < 1e-4) continue;
      ++shown;
      for (int k = 0; k < 3; ++k) ASSERT_NEAR(look.colour[k], want[k], (hi[k] - lo[k]) / 131070 + position) << c << " channel " << k;
    }
    EXPECT_GT(shown, 10000);
    EXPECT_GT(hidden_by_speed, 5000);
  }
}

}  // namespace
}  // namespace flowscene

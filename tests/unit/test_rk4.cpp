// Fixed-step RK4 streamlines: accuracy on circles, order of convergence,
// termination reasons and determinism.
#include "analytic_fields.h"
#include "same_curves.h"
#include "field/builtin_fields.h"
#include "trace/seeding.h"
#include "trace/streamlines.h"

#include <gtest/gtest.h>

#include <cmath>
#include <numbers>
#include <set>

namespace flowscene {
namespace {

// The exact rigid rotation (double, no grid) isolates the integrator's error from
// interpolation and float storage.
using testing::exact_rotation;

double max_radius_error(const Field& f, double step, double radius, int turns) {
  TraceParams p;
  p.step = step;
  p.max_steps = int(std::ceil(turns * 2 * std::numbers::pi * radius / step));
  p.detect_loops = false;  // measure the integrator over many turns
  CurveSet c;
  trace_streamline(f, {0.5 + radius, 0.5, 0.5}, p, c);
  double worst = 0;
  for (const Point3& q : c.positions) worst = std::max(worst, std::fabs(std::hypot(q.x - 0.5, q.y - 0.5) - radius));
  return worst;
}

TEST(Rk4, RotationStaysOnCircle) {
  // Bound: RK4's local error on a circle of radius R is O(h^5 / R^4); ten turns at
  // h = 0.01 on R = 0.3 measured 1.3e-9, asserted below 1e-7.
  auto f = exact_rotation();
  EXPECT_LT(max_radius_error(f, 0.01, 0.3, 10), 1e-7);
  // On the float grid the interpolant is exact for this linear field up to float
  // rounding of the nodes (1e-7 relative): the bound is that rounding.
  UniformGrid g = make_builtin_field("rotation", {{"res", "33"}});
  EXPECT_LT(max_radius_error(g, 0.01, 0.3, 10), 2e-6);
}

TEST(Rk4, FourthOrderConvergence) {
  auto f = exact_rotation();
  double e1 = max_radius_error(f, 0.08, 0.3, 1), e2 = max_radius_error(f, 0.04, 0.3, 1);
  double order = std::log2(e1 / e2);
  // Global error of a fourth-order method falls as h^4: halving h divides it by 16.
  EXPECT_GT(order, 3.5);
  EXPECT_LT(order, 5.5);
}

TEST(Rk4, TerminationReasons) {
  UniformGrid g = make_builtin_field("rotation", {{"res", "17"}});
  TraceParams p;
  p.step = 0.01;
  p.max_steps = 50;
  CurveSet c;
  trace_streamline(g, {0.8, 0.5, 0.5}, p, c);  // circles forever: max_steps
  trace_streamline(g, {0.5, 0.5, 0.5}, p, c);  // on the axis: zero speed
  trace_streamline(g, {1.5, 0.5, 0.5}, p, c);  // seed outside
  p.max_steps = 100000;
  p.max_length = 0.25;
  trace_streamline(g, {0.7, 0.5, 0.5}, p, c);  // max_length
  ASSERT_EQ(c.curves(), 4u);
  EXPECT_EQ(c.termination[0], Termination::max_steps);
  EXPECT_EQ(c.end(0) - c.begin(0), 51u);
  EXPECT_EQ(c.termination[1], Termination::low_speed);
  EXPECT_EQ(c.termination[2], Termination::seed_outside);
  EXPECT_EQ(c.end(2) - c.begin(2), 0u);
  EXPECT_EQ(c.termination[3], Termination::max_length);
  EXPECT_NEAR(c.arc_length[c.end(3) - 1], 0.25, 1e-9);
}

TEST(Rk4, LeavesDomainClippedAtBoundary) {
  // A uniform flow along +x leaves through the face x = 1.
  UniformGrid g = testing::constant_grid(3, 0.5, {1, 0, 0});
  TraceParams p;
  p.step = 0.07;
  CurveSet c;
  trace_streamline(g, {0.1, 0.3, 0.6}, p, c);
  EXPECT_EQ(c.termination[0], Termination::left_domain);
  const Point3 last = c.positions[c.end(0) - 1];
  EXPECT_NEAR(last.x, 1.0, 1e-12);
  EXPECT_NEAR(last.y, 0.3, 1e-12);
  EXPECT_NEAR(c.arc_length[c.end(0) - 1], 0.9, 1e-12);
}

TEST(Rk4, SameCurvesInParallel) {
  UniformGrid g = make_builtin_field("tornado", {{"res", "32"}});
  auto seeds = seed_random_box(g.bounds(), 64, 42);
  TraceParams p;
  p.step = 0.005;
  CurveSet a = trace_streamlines(g, seeds, p);
  CurveSet b;
  for (const auto& s : seeds) trace_streamline(g, s, p, b);
  ASSERT_EQ(a.offsets, b.offsets);
  for (std::size_t i = 0; i < a.points(); ++i) {
    ASSERT_EQ(a.positions[i].x, b.positions[i].x);
    ASSERT_EQ(a.positions[i].z, b.positions[i].z);
  }
}

// One tracer reused from curve to curve (as trace_streamlines and evenly spaced
// placement use it) must trace every curve as a fresh one would: a long orbit that
// grows the loop detector's table, then a seed outside, short curves and the orbit
// again, in both directions.
TEST(Rk4, ReusedTracerTracesAsAFreshOne) {
  UniformGrid g = make_builtin_field("rotation", {{"res", "24"}});
  TraceParams p;
  p.step = 0.002;
  p.max_steps = 5000;
  p.direction = TraceDirection::both;
  const std::vector<Point3> seeds = {{0.9, 0.5, 0.5}, {1.5, 0.5, 0.5}, {0.52, 0.5, 0.3},
                                     {0.98, 0.9, 0.7}, {0.9, 0.5, 0.5}, {0.6, 0.55, 0.5}};
  CurveSet reused, fresh;
  StreamlineTracer tracer(g, p);
  long long reused_steps = 0, fresh_steps = 0;
  for (const Point3& s : seeds) {
    reused_steps += tracer.trace(s, reused).steps;
    fresh_steps += trace_streamline(g, s, p, fresh).steps;
  }
  EXPECT_EQ(reused_steps, fresh_steps);
  EXPECT_GT(reused.end(0) - reused.begin(0), 1000u);  // the long orbit really grew the table
  EXPECT_EQ(reused.termination[0], Termination::closed_loop);
  EXPECT_EQ(reused.termination[1], Termination::seed_outside);
  testing::expect_same_curves(reused, fresh);
}

// trace_streamlines takes RK4 on a uniform grid stage by stage for several curves
// at once; each curve must come out as it does traced alone, bit for bit, with
// the same counts. Enough seeds that every chunk keeps all lanes busy and refills
// them, both directions (a backward part waits for its forward part), and a field
// with NaN nodes, closed orbits and a centre, so the curves end in many ways.
TEST(Rk4, LockstepTracingMatchesOneCurveAtATime) {
  UniformGrid g = make_builtin_field("rotation", {{"res", "24"}});
  for (int k = 8; k < 12; ++k) g.set_node(18, 12, k, {NAN, NAN, NAN});  // a hole some orbits run into
  TraceParams p;
  p.step = 0.01;
  p.max_steps = 150;  // the widest orbits need more
  p.direction = TraceDirection::both;
  const auto seeds = seed_random_box(g.bounds(), 1500, 7);
  TraceStats batch_stats, single_stats;
  const CurveSet batch = trace_streamlines(g, seeds, p, &batch_stats);
  CurveSet single;
  for (const Point3& s : seeds) single_stats += trace_streamline(g, s, p, single);

  std::set<Termination> ends(batch.termination.begin(), batch.termination.end());
  ends.insert(batch.termination_start.begin(), batch.termination_start.end());
  for (Termination t : {Termination::closed_loop, Termination::left_domain, Termination::invalid_value,
                        Termination::max_steps})
    EXPECT_TRUE(ends.count(t)) << to_string(t);
  EXPECT_EQ(batch_stats.steps, single_stats.steps);
  EXPECT_EQ(batch_stats.evaluations, single_stats.evaluations);
  testing::expect_same_curves(batch, single);
}

}  // namespace
}  // namespace flowscene

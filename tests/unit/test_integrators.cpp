// Euler, Dormand-Prince 5(4) and cell-face stepping against exact answers; both
// directions; closed loops; evenly spaced placement.
#include "analytic_fields.h"
#include "same_curves.h"
#include "field/builtin_fields.h"
#include "trace/dopri5.h"
#include "trace/evenly_spaced.h"
#include "trace/streamlines.h"

#include <gtest/gtest.h>
#include <tbb/global_control.h>

#include <algorithm>
#include <cmath>
#include <string>
#include <thread>
#include <numbers>

namespace flowscene {
namespace {

using testing::exact_rotation;

double radius_error(const CurveSet& c, double radius) {
  double worst = 0;
  for (const Point3& q : c.positions) worst = std::max(worst, std::fabs(std::hypot(q.x - 0.5, q.y - 0.5) - radius));
  return worst;
}

CurveSet trace_one(const Field& f, Point3 seed, const TraceParams& p, TraceStats* stats = nullptr) {
  CurveSet c;
  TraceStats s = trace_streamline(f, seed, p, c);
  if (stats) *stats = s;
  return c;
}

TEST(Euler, FirstOrderOnCircle) {
  auto f = exact_rotation();
  TraceParams p;
  p.integrator = Integrator::euler;
  p.detect_loops = false;
  auto err = [&](double h) {
    p.step = h;
    p.max_steps = int(2 * std::numbers::pi * 0.3 / h);
    return radius_error(trace_one(f, {0.8, 0.5, 0.5}, p), 0.3);
  };
  // Euler on a circle drifts outward by about h^2/(2R) per step, so over one turn
  // the drift falls as h: halving h halves the error.
  double order = std::log2(err(0.004) / err(0.002));
  EXPECT_NEAR(order, 1.0, 0.15);
}

TEST(Dopri5, MeetsToleranceAndIsFifthOrder) {
  auto f = exact_rotation();
  TraceParams p;
  p.integrator = Integrator::dopri5;
  p.step = 0;
  p.detect_loops = false;
  p.max_length = 2 * std::numbers::pi * 0.3;  // one turn
  p.max_steps = 100000;
  for (double rtol : {1e-5, 1e-7, 1e-9}) {
    p.rtol = rtol;
    p.atol = rtol * 1e-3;
    TraceStats st;
    CurveSet c = trace_one(f, {0.8, 0.5, 0.5}, p, &st);
    EXPECT_EQ(c.termination[0], Termination::max_length);
    // Global error over one turn stays within a modest multiple of the per-step
    // tolerance times the number of steps (measured well inside that).
    EXPECT_LT(radius_error(c, 0.3), 10 * rtol * double(st.steps)) << rtol;
  }
  // Fixed step: halving the step divides the global error (distance to the exact
  // point at the same arc length, angle s/R) by at least 2^5. (On a circle the
  // along-track error is of higher order; measured ratios tend to 2^6.)
  p.rtol = 1.0;  // accept every step
  p.atol = 1.0;
  auto err = [&](double h) {
    p.step = h;
    p.max_step = h;
    CurveSet c = trace_one(f, {0.8, 0.5, 0.5}, p);
    double worst = 0;
    for (std::size_t i = 0; i < c.points(); ++i) {
      double a = c.arc_length[i] / 0.3;
      worst = std::max(worst, distance(c.positions[i], {0.5 + 0.3 * std::cos(a), 0.5 + 0.3 * std::sin(a), 0.5}));
    }
    return worst;
  };
  double order = std::log2(err(0.05) / err(0.025));
  EXPECT_GT(order, 4.8);
}

TEST(Dopri5, DenseOutputInterpolatesTheStep) {
  // On the exact rotation the continuous extension stays on the circle to O(h^5).
  auto f = exact_rotation();
  RightHandSide rhs = [&](Point3 y) {
    Sample s = f.sample(y);
    double speed = length(s.v);
    return Derivative{s.v / speed, speed, s.status};
  };
  Point3 y0{0.8, 0.5, 0.5};
  Derivative k1 = rhs(y0);
  Dopri5Attempt a = dopri5_attempt(rhs, y0, k1, 0.1, 1e-6, 1e-9);
  ASSERT_EQ(a.status, SampleStatus::ok);
  for (double theta : {0.25, 0.5, 0.75}) {
    Point3 q = dopri5_dense(a, theta);
    EXPECT_NEAR(std::hypot(q.x - 0.5, q.y - 0.5), 0.3, 1e-6);
    // Arc length along the circle is the parameter: angle = theta * h / R.
    double angle = std::atan2(q.y - 0.5, q.x - 0.5);
    EXPECT_NEAR(angle, theta * 0.1 / 0.3, 1e-5);
  }
}

TEST(Dopri5, StiffLinearFieldIsDetected) {
  // v = (-x, -1e6 y): eigenvalues -1 and -1e6. In arc length the unit direction
  // turns over a length |x|/1e6 near y = 0, so explicit steps are stability-bound.
  testing::AnalyticField f([](Point3 p) { return Vec3{-p.x, -1e6 * p.y, 0.0}; }, {{-1, -1, -1}, {2, 1, 1}}, 0.01);
  TraceParams p;
  p.integrator = Integrator::dopri5;
  p.step = 0;
  p.max_steps = 100000;
  CurveSet c = trace_one(f, {1.0, 0.5, 0.0}, p);
  EXPECT_EQ(c.termination[0], Termination::stiff);
}

TEST(CellFace, StepsLandOnFaces) {
  UniformGrid g = testing::constant_grid(5, 0.25, {1.0f, 0.5f, 0.25f});
  TraceParams p;
  p.integrator = Integrator::cellface;
  CurveSet c = trace_one(g, {0.1, 0.1, 0.1}, p);
  EXPECT_EQ(c.termination[0], Termination::left_domain);
  // Every point after the seed lies on a cell face: some coordinate is a multiple
  // of 0.25; the curve is straight along (1, 0.5, 0.25).
  for (std::size_t i = 1; i < c.points(); ++i) {
    const Point3& q = c.positions[i];
    bool on_face = false;
    for (int a = 0; a < 3; ++a) on_face |= std::fabs(q[a] / 0.25 - std::round(q[a] / 0.25)) < 1e-9;
    EXPECT_TRUE(on_face) << i;
    Vec3 d = q - c.positions[0];
    EXPECT_NEAR(length(cross(d, normalize(Vec3{1, 0.5, 0.25}))), 0.0, 1e-9);
  }
  EXPECT_NEAR(c.positions.back().x, 1.0, 1e-9);
}

TEST(Directions, BothJoinsBackwardAndForward) {
  auto g = make_builtin_field("tornado", {{"res", "24"}});
  TraceParams p;
  p.step = 0.01;
  p.max_steps = 50;
  p.direction = TraceDirection::both;
  CurveSet both = trace_one(g, {0.5, 0.3, 0.4}, p);
  p.direction = TraceDirection::forward;
  CurveSet fwd = trace_one(g, {0.5, 0.3, 0.4}, p);
  p.direction = TraceDirection::backward;
  CurveSet bwd = trace_one(g, {0.5, 0.3, 0.4}, p);
  ASSERT_EQ(both.points(), fwd.points() + bwd.points() - 1);
  // Backward part first (reversed), the seed once, then the forward part.
  EXPECT_EQ(both.positions[bwd.points() - 1].x, 0.5);
  EXPECT_EQ(both.positions.back().x, fwd.positions.back().x);
  EXPECT_EQ(both.positions.front().x, bwd.positions.front().x);
  EXPECT_LT(both.arc_length.front(), 0);
  EXPECT_GT(both.arc_length.back(), 0);
  for (std::size_t i = 1; i < both.points(); ++i) EXPECT_GT(both.arc_length[i], both.arc_length[i - 1]);
}

TEST(Loops, ClosedOrbitKeptOnce) {
  auto f = exact_rotation();
  TraceParams p;
  p.step = 0.01;
  p.max_steps = 1000000;
  CurveSet c = trace_one(f, {0.8, 0.5, 0.5}, p);
  ASSERT_EQ(c.termination[0], Termination::closed_loop);
  // One turn: arc length 2 pi R within a step, and the last point lies exactly on
  // one of the first segments (the loop is closed, not left open by a step).
  EXPECT_NEAR(c.arc_length.back(), 2 * std::numbers::pi * 0.3, 0.01);
  const Point3 q = c.positions.back();
  double gap = 1e9;
  for (std::size_t j = 0; j < 3; ++j) {
    Vec3 seg = c.positions[j + 1] - c.positions[j];
    double t = std::clamp(dot(q - c.positions[j], seg) / dot(seg, seg), 0.0, 1.0);
    gap = std::min(gap, distance(q, c.positions[j] + seg * t));
  }
  EXPECT_LT(gap, 1e-12);
}

// Small orbits, 24 and 40 steps a turn (a loop needs 16 steps, and near 17 the
// stall test names the curve first): each closes after its first turn, not its
// second.
TEST(Loops, SmallOrbitsCloseAfterOneTurn) {
  auto f = exact_rotation();
  TraceParams p;
  p.step = 0.01;
  p.max_steps = 1000;
  for (double steps_per_turn : {24.0, 40.0}) {
    const double R = steps_per_turn * p.step / (2 * std::numbers::pi);
    CurveSet c = trace_one(f, {0.5 + R, 0.5, 0.5}, p);
    ASSERT_EQ(c.termination[0], Termination::closed_loop) << steps_per_turn;
    EXPECT_NEAR(c.arc_length.back(), 2 * std::numbers::pi * R, p.step) << steps_per_turn;
  }
}

TEST(EvenlySpaced, LinesKeepTheirDistance) {
  auto g = make_builtin_field("abc", {{"res", "32"}});
  TraceParams p;
  p.step = 0.05;
  p.max_steps = 400;
  EvenlySpacedParams e;
  e.d_sep = 0.8;
  e.max_lines = 60;
  CurveSet c = trace_evenly_spaced(g, p, e);
  ASSERT_GT(c.curves(), 5u);
  // Points of different lines never come closer than d_test (minus one step of slack).
  const double d_test = e.d_test_ratio * e.d_sep;
  double closest = 1e9;
  for (std::size_t a = 0; a < c.curves(); ++a)
    for (std::size_t b = a + 1; b < c.curves(); ++b)
      for (std::size_t i = c.begin(a); i < c.end(a); i += 2)
        for (std::size_t j = c.begin(b); j < c.end(b); j += 2)
          closest = std::min(closest, distance(c.positions[i], c.positions[j]));
  EXPECT_GT(closest, d_test - 2 * p.step);
  int too_close = 0;
  for (std::size_t k = 0; k < c.curves(); ++k)
    too_close += (c.termination[k] == Termination::too_close) + (c.termination_start[k] == Termination::too_close);
  EXPECT_GT(too_close, 0);
}

// With two threads a candidate line's directions run at once (a helper thread)
// and later seeds are checked while the backward part finishes; with one, one
// after the other. Same curves, same counts, closed orbits included (the
// rotation's: its backward part is traced and dropped), and a line limit reached
// inside a station (whose remaining seeds are still tried).
TEST(EvenlySpaced, SameCurvesOnOneAndTwoThreads) {
  if (std::thread::hardware_concurrency() < 2) GTEST_SKIP() << "one hardware thread: no helper thread to compare";
  struct Case {
    const char* field;
    double d_sep, step;
    int max_lines;
  };
  for (const Case& k : {Case{"rotation", 0.06, 0.01, 100000}, Case{"tornado", 0.05, 0.004, 100000},
                        Case{"tornado", 0.04, 0.01, 333}}) {
    const auto g = make_builtin_field(k.field, {{"res", "32"}});
    TraceParams p;
    p.step = k.step;
    p.max_steps = 600;
    EvenlySpacedParams e;
    e.d_sep = k.d_sep;
    e.max_lines = k.max_lines;
    auto place = [&](int threads, TraceStats& stats) {
      tbb::global_control limit(tbb::global_control::max_allowed_parallelism, std::size_t(threads));
      return trace_evenly_spaced(g, p, e, &stats);
    };
    TraceStats one_stats, two_stats;
    const CurveSet one = place(1, one_stats), two = place(2, two_stats);
    ASSERT_GT(one.curves(), 20u) << k.field;
    if (k.max_lines < 100000) {
      EXPECT_GE(int(one.curves()), k.max_lines) << "the limit should be reached";
    }
    testing::expect_same_curves(one, two);
    EXPECT_EQ(one.seeds.size(), two.seeds.size()) << k.field;
    for (std::size_t c = 0; c < std::min(one.seeds.size(), two.seeds.size()); ++c) {
      ASSERT_EQ(one.seeds[c].x, two.seeds[c].x) << c;
      ASSERT_EQ(one.seeds[c].y, two.seeds[c].y) << c;
      ASSERT_EQ(one.seeds[c].z, two.seeds[c].z) << c;
    }
    EXPECT_EQ(one_stats.steps, two_stats.steps) << k.field;
    EXPECT_EQ(one_stats.rejected_steps, two_stats.rejected_steps) << k.field;
    EXPECT_EQ(one_stats.evaluations, two_stats.evaluations) << k.field;
    if (std::string(k.field) == "rotation") {
      const auto closed = std::count(one.termination.begin(), one.termination.end(), Termination::closed_loop);
      EXPECT_GT(closed, 5) << "the rotation's lines should include closed orbits";
    }
  }
}

}  // namespace
}  // namespace flowscene

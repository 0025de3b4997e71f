// Stiff and extreme cases (ctest label "stability"): every trace ends within its
// bound, for the expected reason, with finite output and, where the answer is
// known, within a stated error.
#include "analytic_fields.h"
#include "field/builtin_fields.h"
#include "field/rectilinear_grid.h"
#include "trace/streamlines.h"

#include <gtest/gtest.h>

#include <cmath>
#include <limits>
#include <numbers>

namespace flowscene {
namespace {

using testing::AnalyticField;

constexpr Integrator all_integrators[] = {Integrator::euler, Integrator::rk4, Integrator::dopri5, Integrator::cellface};

// Traces and checks what every case shares: bounded steps, finite output.
CurveSet trace_checked(const Field& f, Point3 seed, TraceParams p, TraceStats* stats = nullptr) {
  CurveSet c;
  TraceStats s = trace_streamline(f, seed, p, c);
  EXPECT_LE(s.steps, 2LL * p.max_steps) << to_string(p.integrator);
  for (std::size_t i = 0; i < c.points(); ++i) {
    EXPECT_TRUE(std::isfinite(c.positions[i].x) && std::isfinite(c.positions[i].y) && std::isfinite(c.positions[i].z));
    EXPECT_TRUE(std::isfinite(c.arc_length[i]) && std::isfinite(c.speed[i]) && std::isfinite(c.time[i]));
  }
  if (stats) *stats = s;
  return c;
}

TraceParams params_for(Integrator i, double step, int max_steps = 20000) {
  TraceParams p;
  p.integrator = i;
  p.step = step;
  p.max_steps = max_steps;
  if (i == Integrator::dopri5) p.step = 0;
  return p;
}

UniformGrid sample_grid(const std::function<Vec3(Point3)>& f, int n, Point3 lo, double h) {
  UniformGrid g({n, n, n}, lo, {h, h, h});
  for (int k = 0; k < n; ++k)
    for (int j = 0; j < n; ++j)
      for (int i = 0; i < n; ++i) {
        Vec3 v = f(g.node_position(i, j, k));
        g.set_node(i, j, k, {float(v.x), float(v.y), float(v.z)});
      }
  return g;
}

TEST(Stability, BoundaryLayerOverSixDecades) {
  // u(y) = 1e3 y^(11/6) on y in [0, 1] with nodes from 1e-6 to 1 (log-spaced) plus
  // the wall: speeds from 1e-8 (first node off the wall) to 1e3. Streamlines are
  // the lines y = const.
  std::vector<double> x, y{0.0}, z{0.0, 0.5};
  for (int i = 0; i <= 20; ++i) x.push_back(i / 20.0);
  for (int j = 0; j <= 60; ++j) y.push_back(1e-6 * std::pow(10.0, 6.0 * j / 60));
  RectilinearGridD g(x, y, z);
  for (int k = 0; k < 2; ++k)
    for (int j = 0; j < g.ny(); ++j)
      for (int i = 0; i < g.nx(); ++i) g.set_node(i, j, k, {1e3 * std::pow(y[j], 11.0 / 6.0), 0, 0});
  EXPECT_NEAR(g.node(0, 1, 0).x, 1e-8, 1e-20);
  for (Integrator in : all_integrators)
    for (double y0 : {2e-6, 3e-4, 0.05, 0.9}) {
      CurveSet c = trace_checked(g, {0.05, y0, 0.25}, params_for(in, 0.01));
      EXPECT_EQ(c.termination[0], Termination::left_domain) << to_string(in) << " y0=" << y0;
      EXPECT_NEAR(c.positions.back().x, 1.0, 1e-12);
      for (const Point3& q : c.positions) ASSERT_NEAR(q.y, y0, 1e-12 * y0 + 1e-18);
    }
}

TEST(Stability, CriticalPoints) {
  const Bounds3 box{{-1, -1, -1}, {1, 1, 1}};
  AnalyticField sink([](Point3 p) { return Vec3{-0.3 * p.x - p.y, p.x - 0.3 * p.y, -p.z}; }, box, 0.01);
  AnalyticField source([](Point3 p) { return Vec3{0.3 * p.x - p.y, p.x + 0.3 * p.y, p.z}; }, box, 0.01);
  AnalyticField saddle([](Point3 p) { return Vec3{p.x, -p.y, 0.0}; }, box, 0.01);
  AnalyticField centre([](Point3 p) { return Vec3{-p.y, p.x, 0.0}; }, box, 0.01);
  for (Integrator in : {Integrator::euler, Integrator::rk4, Integrator::dopri5}) {
    TraceParams p = params_for(in, 0.01, 200000);
    CurveSet c = trace_checked(sink, {0.5, 0.2, 0.3}, p);
    EXPECT_EQ(c.termination[0], Termination::low_speed) << to_string(in);
    EXPECT_LT(length(c.positions.back() - Point3{}), 0.05) << to_string(in);

    c = trace_checked(source, {0.01, 0.0, 0.01}, p);
    EXPECT_EQ(c.termination[0], Termination::left_domain) << to_string(in);

    c = trace_checked(saddle, {0.0, 0.8, 0.0}, p);  // on the stable manifold
    EXPECT_EQ(c.termination[0], Termination::low_speed) << to_string(in);
    EXPECT_LT(std::fabs(c.positions.back().y), 0.05);
    c = trace_checked(saddle, {0.01, 0.8, 0.0}, p);  // beside it: out along x
    EXPECT_EQ(c.termination[0], Termination::left_domain) << to_string(in);
    EXPECT_NEAR(c.positions.back().x, 1.0, 1e-12);
  }
  for (Integrator in : {Integrator::rk4, Integrator::dopri5}) {
    CurveSet c = trace_checked(centre, {0.5, 0.0, 0.0}, params_for(in, 0.01, 200000));
    EXPECT_EQ(c.termination[0], Termination::closed_loop) << to_string(in);
    // The closing point lies on a chord of the circle: within its sag h^2/(8R) = 2.5e-5.
    for (const Point3& q : c.positions) ASSERT_NEAR(std::hypot(q.x, q.y), 0.5, 3e-5) << to_string(in);
  }
}

TEST(Stability, StiffLinearField) {
  // Eigenvalues -1 and -1e6. dopri5 reports stiffness (Hairer's test); the
  // fixed-step methods zig-zag across y = 0 without progress, and the stall test
  // reports that as stiff too. Nothing blows up: the unit direction is bounded.
  AnalyticField stiff([](Point3 p) { return Vec3{-p.x, -1e6 * p.y, 0.0}; }, {{-1, -1, -1}, {2, 1, 1}}, 0.01);
  CurveSet c = trace_checked(stiff, {1.0, 0.5, 0.0}, params_for(Integrator::dopri5, 0, 100000));
  EXPECT_EQ(c.termination[0], Termination::stiff);
  for (Integrator in : {Integrator::euler, Integrator::rk4}) {
    c = trace_checked(stiff, {1.0, 0.5, 0.0}, params_for(in, 0.01, 100000));
    EXPECT_EQ(c.termination[0], Termination::stiff) << to_string(in);
    EXPECT_LT(std::fabs(c.positions.back().y), 0.02) << to_string(in);
  }
}

TEST(Stability, NaNAndInfHoles) {
  for (float bad : {std::numeric_limits<float>::quiet_NaN(), std::numeric_limits<float>::infinity()}) {
    UniformGrid g = sample_grid([](Point3) { return Vec3{1, 0, 0}; }, 11, {0, 0, 0}, 0.1);
    g.set_node(6, 5, 5, {bad, 0, 0});
    for (Integrator in : all_integrators) {
      CurveSet c = trace_checked(g, {0.05, 0.5, 0.5}, params_for(in, 0.01));
      EXPECT_EQ(c.termination[0], Termination::invalid_value) << to_string(in);
      EXPECT_LT(c.positions.back().x, 0.6 + 1e-9);
      EXPECT_GT(c.positions.back().x, 0.45);
      // A line that passes beside the hole is not affected by it.
      c = trace_checked(g, {0.05, 0.2, 0.5}, params_for(in, 0.01));
      EXPECT_EQ(c.termination[0], Termination::left_domain) << to_string(in);
    }
  }
}

TEST(Stability, AllZeroField) {
  UniformGrid g({4, 4, 4}, {0, 0, 0}, {1, 1, 1});
  for (Integrator in : all_integrators) {
    CurveSet c = trace_checked(g, {1.5, 1.5, 1.5}, params_for(in, 0.1));
    EXPECT_EQ(c.termination[0], Termination::low_speed);
    EXPECT_EQ(c.points(), 1u);
  }
}

TEST(Stability, TinyAndHugeMagnitudes) {
  // Geometric streamlines do not depend on magnitude: the same rotation scaled by
  // 1e-30 or 1e30 gives the same circle (float storage holds both).
  for (double scale : {1e-30, 1.0, 1e30}) {
    UniformGrid g = sample_grid([&](Point3 p) { return scale * Vec3{-(p.y - 0.5), p.x - 0.5, 0.0}; }, 17, {0, 0, 0},
                                1.0 / 16);
    for (Integrator in : {Integrator::rk4, Integrator::dopri5}) {
      CurveSet c = trace_checked(g, {0.8, 0.5, 0.5}, params_for(in, 0.01, 100000));
      EXPECT_EQ(c.termination[0], Termination::closed_loop) << scale << " " << to_string(in);
      // Within the closing chord's sag h^2/(8R) = 4.2e-5.
      for (const Point3& q : c.positions) ASSERT_NEAR(std::hypot(q.x - 0.5, q.y - 0.5), 0.3, 5e-5) << scale;
    }
    // Time parametrization adapts dopri5's step to the speed.
    TraceParams p = params_for(Integrator::dopri5, 0, 100000);
    p.parametrization = Parametrization::time;
    CurveSet c = trace_checked(g, {0.8, 0.5, 0.5}, p);
    EXPECT_EQ(c.termination[0], Termination::closed_loop) << scale;
    EXPECT_NEAR(c.time.back() * scale, 2 * std::numbers::pi, 1e-3) << scale;  // period 2 pi / scale
  }
}

TEST(Stability, GridOneCellThick) {
  for (int nz : {2, 1}) {
    UniformGrid g({9, 9, nz}, {0, 0, 0}, {0.125, 0.125, 0.125});
    for (int k = 0; k < nz; ++k)
      for (int j = 0; j < 9; ++j)
        for (int i = 0; i < 9; ++i) g.set_node(i, j, k, {1.0f, 0.3f, 0.0f});
    const double z = nz == 2 ? 0.06 : 0.0;
    for (Integrator in : all_integrators) {
      CurveSet c = trace_checked(g, {0.1, 0.1, z}, params_for(in, 0.01));
      EXPECT_EQ(c.termination[0], Termination::left_domain) << nz << " " << to_string(in);
      EXPECT_NEAR(c.positions.back().x, 1.0, 1e-12);
      for (const Point3& q : c.positions) ASSERT_EQ(q.z, z);
    }
  }
}

TEST(Stability, SeedsOutsideAndOnTheBoundary) {
  UniformGrid g = sample_grid([](Point3) { return Vec3{1, 0, 0}; }, 5, {0, 0, 0}, 0.25);
  for (Integrator in : all_integrators) {
    CurveSet c = trace_checked(g, {1.5, 0.5, 0.5}, params_for(in, 0.01));
    EXPECT_EQ(c.termination[0], Termination::seed_outside);
    EXPECT_EQ(c.points(), 0u);
    c = trace_checked(g, {1.0, 0.5, 0.5}, params_for(in, 0.01));  // on the outflow face
    EXPECT_EQ(c.termination[0], Termination::left_domain) << to_string(in);
    EXPECT_EQ(c.points(), 1u);
    c = trace_checked(g, {0.0, 0.5, 0.5}, params_for(in, 0.01));  // on the inflow face
    EXPECT_EQ(c.termination[0], Termination::left_domain);
    EXPECT_NEAR(c.positions.back().x, 1.0, 1e-12);
    c = trace_checked(g, {std::nan(""), 0.5, 0.5}, params_for(in, 0.01));
    EXPECT_EQ(c.termination[0], Termination::seed_outside);
  }
}

TEST(Stability, ClosedOrbitForAMillionSteps) {
  // RK4 with h = 0.01 on the exact rotation, loop detection off: one million steps
  // (5,300 turns) end by max_steps, staying on the circle (measured drift 1.8e-6).
  auto f = testing::exact_rotation();
  TraceParams p = params_for(Integrator::rk4, 0.01, 1000000);
  p.detect_loops = false;
  TraceStats st;
  CurveSet c = trace_checked(f, {0.8, 0.5, 0.5}, p, &st);
  EXPECT_EQ(c.termination[0], Termination::max_steps);
  EXPECT_EQ(st.steps, 1000000);
  double worst = 0;
  for (const Point3& q : c.positions) worst = std::max(worst, std::fabs(std::hypot(q.x - 0.5, q.y - 0.5) - 0.3));
  EXPECT_LT(worst, 5e-6);
}

}  // namespace
}  // namespace flowscene

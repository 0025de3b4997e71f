// Derived quantities against analytic answers: rigid rotation, pure strain, a
// source, and ABC flow (a Beltrami field: curl v = v, so helicity = |v|^2).
#include "analytic_fields.h"
#include "field/builtin_fields.h"
#include "field/derived_quantities.h"
#include "util/errors.h"
#include "volume/quantity_volume.h"

#include <gtest/gtest.h>

#include <cmath>
#include <numbers>

namespace flowscene {
namespace {

// Rotation about z at angular speed w: v = w e_z x (p - c).
AnalyticField rotation(double w) {
  return AnalyticField([w](Point3 p) { return Vec3{-w * (p.y - 0.5), w * (p.x - 0.5), 0.0}; }, {{0, 0, 0}, {1, 1, 1}},
                       0.01);
}

TEST(DerivedQuantities, RigidRotationHasVorticityTwiceOmegaAndNoDivergence) {
  const double w = 3.0;
  AnalyticField f = rotation(w);
  for (Point3 p : {Point3{0.5, 0.5, 0.5}, Point3{0.2, 0.7, 0.1}, Point3{0.0, 0.0, 0.0} /* corner: one-sided */}) {
    auto J = velocity_gradient(f, p);
    ASSERT_TRUE(J);
    const Vec3 omega = vorticity(*J);
    EXPECT_NEAR(omega.x, 0, 1e-9);
    EXPECT_NEAR(omega.y, 0, 1e-9);
    EXPECT_NEAR(omega.z, 2 * w, 1e-9);
    EXPECT_NEAR(*evaluate_quantity(f, Quantity::divergence, p, {}), 0, 1e-9);
    // S = 0 and |Omega|_F^2 = 2 w^2, so Q = w^2; S^2 + Omega^2 = diag(-w^2, -w^2, 0): lambda2 = -w^2.
    EXPECT_NEAR(*evaluate_quantity(f, Quantity::q_criterion, p, {}), w * w, 1e-8);
    EXPECT_NEAR(*evaluate_quantity(f, Quantity::lambda2, p, {}), -w * w, 1e-8);
    EXPECT_NEAR(*evaluate_quantity(f, Quantity::helicity, p, {}), 0, 1e-9);  // v is perpendicular to omega
  }
}

TEST(DerivedQuantities, PureStrainAndSource) {
  // v = (x, -y, 0): S = diag(1, -1, 0), no rotation. Q = -|S|^2 / 2 = -1; S^2 = diag(1, 1, 0): lambda2 = 1 > 0.
  AnalyticField strain([](Point3 p) { return Vec3{p.x, -p.y, 0.0}; }, {{-1, -1, -1}, {1, 1, 1}}, 0.01);
  EXPECT_NEAR(*evaluate_quantity(strain, Quantity::q_criterion, {0.3, 0.2, 0.1}, {}), -1.0, 1e-8);
  EXPECT_NEAR(*evaluate_quantity(strain, Quantity::lambda2, {0.3, 0.2, 0.1}, {}), 1.0, 1e-8);
  EXPECT_NEAR(*evaluate_quantity(strain, Quantity::vorticity_magnitude, {0.3, 0.2, 0.1}, {}), 0.0, 1e-9);
  // v = (x, y, z): divergence 3 everywhere.
  AnalyticField source([](Point3 p) { return Vec3{p.x, p.y, p.z}; }, {{-1, -1, -1}, {1, 1, 1}}, 0.01);
  EXPECT_NEAR(*evaluate_quantity(source, Quantity::divergence, {0.5, -0.5, 0.9}, {}), 3.0, 1e-9);
}

TEST(DerivedQuantities, AbcFlowIsBeltrami) {
  // Central differences with step h have error h^2/6 |v'''|; |v'''| <= |v| <= 4.2
  // for ABC, so at h = 1e-3 the formula gives helicity = |v|^2 within 1e-5.
  const double two_pi = 2 * std::numbers::pi;
  AnalyticField abc(abc_velocity, {{0, 0, 0}, {two_pi, two_pi, two_pi}}, 1e-3);
  for (Point3 p : {Point3{1, 2, 3}, Point3{4.5, 0.5, 2.5}, Point3{3, 3, 3}}) {
    const Vec3 v = abc_velocity(p);
    const Vec3 omega = vorticity(*velocity_gradient(abc, p));
    EXPECT_NEAR(distance(Point3{} + omega, Point3{} + v), 0, 1e-5) << "curl v = v";
    EXPECT_NEAR(*evaluate_quantity(abc, Quantity::helicity, p, {}), dot(v, v), 1e-4);
  }
  // On the 64^3 grid (trilinear, step one cell = 0.0997): helicity within 3% of
  // |v|^2 in the mean over a volume (measured 0.33%).
  const UniformGrid grid = make_builtin_field("abc", {{"res", "64"}});
  QuantityVolume h = sample_quantity_volume(grid, Quantity::helicity, two_pi / 24);
  double err = 0, norm = 0;
  for (int k = 0; k < h.lattice.nz; ++k)
    for (int j = 0; j < h.lattice.ny; ++j)
      for (int i = 0; i < h.lattice.nx; ++i) {
        const Vec3 v = abc_velocity(h.lattice.centre(i, j, k));
        ASSERT_TRUE(h.valid[h.lattice.index(i, j, k)]);
        err += std::fabs(h.value[h.lattice.index(i, j, k)] - dot(v, v));
        norm += dot(v, v);
      }
  EXPECT_LT(err / norm, 0.03);
}

TEST(DerivedQuantities, PerturbationSpeedSubtractsTheFreeStream) {
  // A uniform stream (2, 0, 0) plus a small swirl near the centre: the faces'
  // mean is the free stream, so the perturbation vanishes where the swirl does.
  AnalyticField f(
      [](Point3 p) {
        const double r2 = (p.x - 0.5) * (p.x - 0.5) + (p.y - 0.5) * (p.y - 0.5);
        const double s = std::exp(-r2 / 0.005);
        return Vec3{2.0 - s * (p.y - 0.5), s * (p.x - 0.5), 0.0};
      },
      {{0, 0, 0}, {1, 1, 1}}, 0.01);
  const Vec3 v_inf = estimate_free_stream(f);
  EXPECT_NEAR(v_inf.x, 2.0, 1e-6);
  EXPECT_NEAR(v_inf.y, 0.0, 1e-6);
  EXPECT_NEAR(*evaluate_quantity(f, Quantity::perturbation_speed, {0.05, 0.05, 0.5}, v_inf), 0.0, 1e-6);
  EXPECT_GT(*evaluate_quantity(f, Quantity::perturbation_speed, {0.55, 0.5, 0.5}, v_inf), 0.01);
}

TEST(DerivedQuantities, HistogramCountsEveryValidVoxel) {
  const UniformGrid grid = make_builtin_field("tornado", {{"res", "32"}});
  QuantityVolume s = sample_quantity_volume(grid, Quantity::speed, 1.0 / 16);
  Histogram h = histogram_of(s, 10);
  long long total = 0;
  for (long long c : h.counts) total += c;
  EXPECT_EQ(total, h.samples);
  EXPECT_EQ(h.samples, (long long)s.lattice.count());
  EXPECT_LT(h.lo, h.hi);
  EXPECT_GT(h.counts.front() + h.counts.back(), 0);  // the extremes land in the end bins
}

TEST(DerivedQuantities, NamesRoundTripAndUnknownNamesAreRefused) {
  for (Quantity q : {Quantity::speed, Quantity::vorticity_magnitude, Quantity::helicity, Quantity::divergence,
                     Quantity::q_criterion, Quantity::lambda2, Quantity::perturbation_speed})
    EXPECT_EQ(parse_quantity(to_string(q)), q);
  EXPECT_THROW(parse_quantity("vorticty"), UsageError);
}

}  // namespace
}  // namespace flowscene

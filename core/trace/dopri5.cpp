#include "trace/dopri5.h"

#include <algorithm>
#include <cmath>

namespace flowscene {

namespace {
// Butcher tableau of Dormand & Prince (1980), RK5(4)7M. The stage times
// (1/5, 3/10, 4/5, 8/9, 1, 1) are not needed: the field does not depend on time.
constexpr double a21 = 1.0 / 5;
constexpr double a31 = 3.0 / 40, a32 = 9.0 / 40;
constexpr double a41 = 44.0 / 45, a42 = -56.0 / 15, a43 = 32.0 / 9;
constexpr double a51 = 19372.0 / 6561, a52 = -25360.0 / 2187, a53 = 64448.0 / 6561, a54 = -212.0 / 729;
constexpr double a61 = 9017.0 / 3168, a62 = -355.0 / 33, a63 = 46732.0 / 5247, a64 = 49.0 / 176,
                 a65 = -5103.0 / 18656;
// Fifth-order weights (also row 7 of the tableau: the FSAL stage).
constexpr double b1 = 35.0 / 384, b3 = 500.0 / 1113, b4 = 125.0 / 192, b5 = -2187.0 / 6784, b6 = 11.0 / 84;
// Error weights: fifth- minus fourth-order.
constexpr double e1 = 71.0 / 57600, e3 = -71.0 / 16695, e4 = 71.0 / 1920, e5 = -17253.0 / 339200, e6 = 22.0 / 525,
                 e7 = -1.0 / 40;
// Shampine's continuous extension, as used in Hairer's DOPRI5.
constexpr double d1 = -12715105075.0 / 11282082432, d3 = 87487479700.0 / 32700410799,
                 d4 = -10690763975.0 / 1880347072, d5 = 701980252875.0 / 199316789632,
                 d6 = -1453857185.0 / 822651844, d7 = 69997945.0 / 29380423;
}  // namespace

Dopri5Attempt dopri5_attempt(const RightHandSide& f, Point3 y0, const Derivative& k1, double h, double rtol,
                             double atol) {
  Dopri5Attempt a;
  a.y0 = y0;
  a.h = h;
  Vec3* k = a.k;
  k[0] = k1.d;
  auto stage = [&](int i, Point3 y) {
    Derivative r = f(y);
    ++a.evaluations;
    if (r.status != SampleStatus::ok) {
      a.status = r.status;
      return false;
    }
    k[i] = r.d;
    if (i == 6) a.k7 = r;
    return true;
  };
  if (!stage(1, y0 + h * (a21 * k[0]))) return a;
  if (!stage(2, y0 + h * (a31 * k[0] + a32 * k[1]))) return a;
  if (!stage(3, y0 + h * (a41 * k[0] + a42 * k[1] + a43 * k[2]))) return a;
  if (!stage(4, y0 + h * (a51 * k[0] + a52 * k[1] + a53 * k[2] + a54 * k[3]))) return a;
  const Point3 y6 = y0 + h * (a61 * k[0] + a62 * k[1] + a63 * k[2] + a64 * k[3] + a65 * k[4]);
  if (!stage(5, y6)) return a;
  a.y1 = y0 + h * (b1 * k[0] + b3 * k[2] + b4 * k[3] + b5 * k[4] + b6 * k[5]);
  if (!stage(6, a.y1)) return a;

  const Vec3 err = h * (e1 * k[0] + e3 * k[2] + e4 * k[3] + e5 * k[4] + e6 * k[5] + e7 * k[6]);
  // Error per unit step (Shampine): the local error is measured against the
  // distance the step moves, not against the coordinates. Hairer's scale
  // rtol*|y_i| would make accuracy depend on where the domain sits (a grid at
  // x = 1000 would get a 1000 times looser tolerance); this one is the same under
  // any translation or rotation, and a curve's global error grows like rtol times
  // its length.
  const double scale = atol + rtol * length(a.y1 - y0);
  a.error = length(err) / (scale * std::sqrt(3.0));
  // Stages 6 and 7 are both at the end of the step, so their difference over the
  // difference of their points estimates the Jacobian's largest eigenvalue.
  const double dy = length(a.y1 - y6);
  a.h_lambda = dy > 0 ? h * length(k[6] - k[5]) / dy : 0.0;
  return a;
}

Point3 dopri5_dense(const Dopri5Attempt& a, double theta) {
  const Vec3 ydiff = a.y1 - a.y0;
  const Vec3 bspl = a.h * a.k[0] - ydiff;
  const Vec3 r4 = ydiff - a.h * a.k[6] - bspl;
  const Vec3 r5 = a.h * (d1 * a.k[0] + d3 * a.k[2] + d4 * a.k[3] + d5 * a.k[4] + d6 * a.k[5] + d7 * a.k[6]);
  const double t1 = 1.0 - theta;
  return a.y0 + theta * (ydiff + t1 * (bspl + theta * (r4 + t1 * r5)));
}

double dopri5_next_step(double h, double error, bool after_rejection) {
  double factor = error > 0 ? 0.9 * std::pow(error, -0.2) : 10.0;
  factor = std::clamp(factor, 0.2, after_rejection ? 1.0 : 10.0);
  return h * factor;
}

bool StiffnessDetector::accepted(double h_lambda) {
  if (h_lambda > 3.25) {
    nonstiff_steps_ = 0;
    return ++stiff_steps_ >= 15;
  }
  if (++nonstiff_steps_ >= 6) stiff_steps_ = 0;
  return false;
}

}  // namespace flowscene

// Dormand-Prince 5(4): an embedded Runge-Kutta pair with error control, dense
// output and Hairer's stiffness test.
//
// Dormand & Prince, "A family of embedded Runge-Kutta formulae", J. Comp. Appl.
// Math. 6 (1980); the error norm, step-size rule, continuous extension and
// stiffness test follow Hairer, Norsett & Wanner, "Solving ODEs I" (II.4, II.6)
// and Hairer & Wanner "Solving ODEs II" (IV.2). The pair is FSAL: the last stage
// of an accepted step is the first stage of the next, so an accepted step costs
// six evaluations.
//
// The caller supplies the right-hand side; a stage that cannot be evaluated (the
// point is outside the domain, or the field is NaN there) makes the attempt fail
// with that status, and the caller decides (shrink the step, clip, or stop).
#pragma once

#include "field/field.h"

#include <functional>

namespace flowscene {

// dy/dx at a point: the direction to integrate and whether it could be evaluated.
struct Derivative {
  Vec3 d;
  double speed = 0;  // |v|, field units
  SampleStatus status = SampleStatus::ok;
};
using RightHandSide = std::function<Derivative(Point3)>;

struct Dopri5Attempt {
  SampleStatus status = SampleStatus::ok;  // not ok: some stage failed; nothing else is valid
  Point3 y1;                               // fifth-order solution after step h
  Derivative k7;                           // f(y1): the next step's first stage
  double error = 0;   // |local error| / (sqrt(3) (atol + rtol |y1 - y0|)); acceptable when <= 1
  double h_lambda = 0;  // estimate of h * |lambda_max| for the stiffness test
  int evaluations = 0;
  // For dense output: the stages.
  Vec3 k[7];
  Point3 y0;
  double h = 0;
};

// One trial step of size h from y0 with first stage k1 (= f(y0)).
// rtol is relative to the step's displacement |y1 - y0| (error per unit step),
// atol absolute (world units).
Dopri5Attempt dopri5_attempt(const RightHandSide& f, Point3 y0, const Derivative& k1, double h, double rtol,
                             double atol);

// The continuous extension of an accepted step at theta in [0, 1] (fourth order).
Point3 dopri5_dense(const Dopri5Attempt& a, double theta);

// Next step size from the error norm (safety 0.9, factor limited to [0.2, 10];
// after a rejection the step may not grow). A PI controller (Gustafsson, as in
// Hairer's DOPRI5) was measured here too: fewer rejections but more steps, 13%
// more evaluations on analytic ABC at rtol 1e-6.
double dopri5_next_step(double h, double error, bool after_rejection);

// Hairer's stiffness test: h*lambda > 3.25 on 15 accepted steps (a run reset by 6
// non-stiff steps in a row) flags the problem as stiff.
class StiffnessDetector {
 public:
  // Returns true when stiffness is detected after this accepted step.
  bool accepted(double h_lambda);

 private:
  int stiff_steps_ = 0;
  int nonstiff_steps_ = 0;
};

}  // namespace flowscene

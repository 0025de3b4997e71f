// Analytic fields for tests (core's AnalyticField, evaluated in double with no
// grid), so the integrators' own errors can be measured against exact answers.
#pragma once

#include "field/analytic_field.h"

namespace flowscene::testing {

using flowscene::AnalyticField;

// Rigid rotation about the z axis through (0.5, 0.5): exact circles.
inline AnalyticField exact_rotation() {
  return AnalyticField([](Point3 p) { return Vec3{-(p.y - 0.5), p.x - 0.5, 0.0}; }, {{0, 0, 0}, {1, 1, 1}}, 0.01);
}

}  // namespace flowscene::testing

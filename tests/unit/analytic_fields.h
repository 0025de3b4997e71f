// Analytic fields for tests (core's AnalyticField, evaluated in double with no
// grid), so the integrators' own errors can be measured against exact answers.
#pragma once

#include "field/analytic_field.h"
#include "field/uniform_grid.h"

#include <array>

namespace flowscene::testing {

using flowscene::AnalyticField;

// Rigid rotation about the z axis through (0.5, 0.5): exact circles.
inline AnalyticField exact_rotation() {
  return AnalyticField([](Point3 p) { return Vec3{-(p.y - 0.5), p.x - 0.5, 0.0}; }, {{0, 0, 0}, {1, 1, 1}}, 0.01);
}

// An n^3 grid with spacing h from the origin holding the same vector everywhere.
inline UniformGrid constant_grid(int n, double h, std::array<float, 3> v) {
  UniformGrid g({n, n, n}, {0, 0, 0}, {h, h, h});
  for (int k = 0; k < n; ++k)
    for (int j = 0; j < n; ++j)
      for (int i = 0; i < n; ++i) g.set_node(i, j, k, v);
  return g;
}

}  // namespace flowscene::testing

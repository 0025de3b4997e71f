// Quantities derived from a velocity field, on any Field: speed, vorticity,
// helicity, divergence, the Q-criterion, lambda2 and the perturbation velocity.
//
// Derivatives are central differences of the interpolated field with a step of
// the local cell size (one-sided where a neighbour falls outside the domain), so
// the same code serves uniform, rectilinear, curvilinear and analytic fields. On a
// field that is linear over the stencil the differences are exact.
#pragma once

#include "field/field.h"

#include <array>
#include <optional>
#include <string>
#include <vector>

namespace flowscene {

enum class Quantity {
  speed,                // |v|
  vorticity_magnitude,  // |curl v|
  helicity,             // v . curl v, signed (its sign is the vortex's sense of rotation, seed 002)
  divergence,           // div v
  q_criterion,          // Q = (|Omega|^2 - |S|^2) / 2 (Hunt, Wray & Moin 1988): > 0 where rotation dominates strain
  lambda2,              // middle eigenvalue of S^2 + Omega^2 (Jeong & Hussain 1995): < 0 inside vortex cores
  perturbation_speed,   // |v - v_inf| (seed 002: the free stream subtracted)
  // Scalars a field carries (a PLOT3D solution's, seed 002 figs. 2-3):
  density,      // rho
  pressure,     // p = (gamma - 1) (e - rho |v|^2 / 2), ideal gas with gamma = 1.4
  mach_number,  // |v| / c with c = sqrt(gamma p / rho)
};

const char* to_string(Quantity q);
Quantity parse_quantity(const std::string& text);  // throws UsageError listing the names
bool needs_gradient(Quantity q);

// The field's scalar array a quantity reads (density, pressure, mach_number), or -1
// for quantities derived from the vectors.
int field_scalar_index(const Field& field, Quantity q);
// Throws UsageError when the field cannot give q (a scalar it does not carry).
void require_quantity(const Field& field, Quantity q);

// The velocity gradient J[i][j] = d v_i / d x_j at p; nullopt where p or every
// neighbour on some axis is outside the domain, or the field is not finite there.
std::optional<std::array<std::array<double, 3>, 3>> velocity_gradient(const Field& field, Point3 p);

Vec3 vorticity(const std::array<std::array<double, 3>, 3>& J);
double q_criterion(const std::array<std::array<double, 3>, 3>& J);
double lambda2(const std::array<std::array<double, 3>, 3>& J);

// The free stream: the one the field states (Field::free_stream), or estimated as
// the mean velocity over the domain's six faces (where a body's wake and boundary
// layer weigh least), sampled n x n per face.
Vec3 estimate_free_stream(const Field& field, int n = 16);

// The quantity at p; nullopt where it cannot be evaluated (outside, NaN).
std::optional<double> evaluate_quantity(const Field& field, Quantity q, Point3 p, const Vec3& free_stream);

}  // namespace flowscene

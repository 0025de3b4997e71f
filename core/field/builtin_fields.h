// Built-in analytic fields, sampled onto uniform grids.
//
// They exist so that every stage can be tested against known answers and so that
// `flowscene demo` needs no input file:
//  - tornado:  Crawfis's tornado on the unit cube (time-dependent); the formula is
//              evaluated in float arithmetic exactly as published.
//  - rotation: rigid rotation about the z axis, v = omega x (p - c) with omega = z,
//              c = (0.5, 0.5, 0.5): streamlines are exact circles.
//  - abc:      Arnold-Beltrami-Childress flow with A = sqrt(3), B = sqrt(2), C = 1
//              on [0, 2*pi]^3: a Beltrami field (curl v = v).
#pragma once

#include "field/uniform_grid.h"

#include <array>
#include <map>
#include <string>
#include <vector>

namespace flowscene {

// Crawfis's tornado at (x, y, z) and time t, in float arithmetic.
std::array<float, 3> tornado_velocity(float x, float y, float z, float t);

// Rigid rotation about the z axis through (0.5, 0.5, *), angular speed 1 rad/unit.
Vec3 rotation_velocity(Point3 p);

// ABC flow with A = sqrt(3), B = sqrt(2), C = 1.
Vec3 abc_velocity(Point3 p);

struct BuiltinInfo {
  std::string name;
  std::string summary;
  std::vector<std::string> options;  // recognized ?key=value options
};
const std::vector<BuiltinInfo>& builtin_fields();

// What a built-in's name and options ask for, checked as make_builtin_field
// checks them (names, option keys and values, and the memory the grid needs)
// without building anything. Throws UsageError.
struct BuiltinRequest {
  int res = 64;
  float time = 0;
};
BuiltinRequest check_builtin_field(const std::string& name, const std::map<std::string, std::string>& options);

// Samples the named built-in onto a res^3 grid. options hold the parsed field-spec
// options (res, time); unknown names or options throw UsageError.
UniformGrid make_builtin_field(const std::string& name, const std::map<std::string, std::string>& options);

}  // namespace flowscene

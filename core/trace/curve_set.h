// CurveSet: many polylines in parallel arrays, the one curve type of flowscene.
//
// Streamlines, bundle strips and tube centre lines are all CurveSets. Curve c owns
// points [offsets[c], offsets[c+1]). Per-point attributes (arc length, speed, radius,
// colour) and per-curve attributes (seed, termination reason) sit beside the
// positions, so every consumer (voxelizers, exporters, renderers) reads them
// without conversion.
#pragma once

#include "util/vec3.h"

#include <array>
#include <cstdint>
#include <string>
#include <vector>

namespace flowscene {

// Why a streamline ended. Every curve ends for one recorded reason.
enum class Termination : std::uint8_t {
  left_domain,  // the last segment is clipped at the domain boundary
  low_speed,    // speed fell below min_speed (critical point or stagnation)
  max_steps,
  max_length,
  invalid_value,  // the field returned NaN or Inf
  seed_outside,   // the seed itself was outside the domain
};
const char* to_string(Termination t);
inline constexpr int termination_count = 6;

struct CurveSet {
  std::vector<std::uint32_t> offsets{0};  // size curves()+1
  std::vector<Point3> positions;           // world units
  std::vector<double> arc_length;          // world units from the seed (signed backward)
  std::vector<double> speed;               // |v| at each point, field units

  std::vector<Point3> seeds;               // per curve
  std::vector<Termination> termination;    // per curve

  std::size_t curves() const { return offsets.size() - 1; }
  std::size_t points() const { return positions.size(); }
  std::size_t begin(std::size_t c) const { return offsets[c]; }
  std::size_t end(std::size_t c) const { return offsets[c + 1]; }
};

}  // namespace flowscene

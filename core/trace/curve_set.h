// CurveSet: many polylines in parallel arrays, the one curve type of flowscene.
//
// Streamlines, bundle strips and tube centre lines are all CurveSets. Curve c owns
// points [offsets[c], offsets[c+1]). Per-point attributes (arc length, speed, radius,
// colour) and per-curve attributes (seed, termination reason) sit beside the
// positions, so every consumer (voxelizers, exporters, renderers) reads them
// without conversion.
#pragma once

#include "util/large_page_allocator.h"
#include "util/vec3.h"

#include <array>
#include <cstdint>
#include <string>
#include <vector>

namespace flowscene {

// Why a streamline ended. Every curve end has one recorded reason.
enum class Termination : std::uint8_t {
  left_domain,     // the last segment is clipped exactly at the domain boundary
  low_speed,       // speed fell below min_speed (critical point or stagnation)
  max_steps,
  max_length,
  closed_loop,     // the curve came back onto itself; one closed loop is kept
  too_close,       // evenly spaced placement: within d_test of another line
  step_underflow,  // adaptive step fell below min_step
  stiff,           // Hairer's stiffness test fired (dopri5)
  invalid_value,   // the field returned NaN or Inf
  seed_outside,    // the seed itself was outside the domain (empty curve)
  seed,            // not an end of tracing: the curve starts at its seed (forward-only traces)
};
const char* to_string(Termination t);
inline constexpr int termination_count = 11;

// Per-point arrays: a traced CurveSet can hold hundreds of MB, written once, so
// they take huge pages (joining 10,000 traced curves spent half the trace in 4 KiB
// page faults). Like every LargePageAllocator array, resize(n) leaves new values
// unset: fill them, or use assign(n, value).
template <typename T>
using PointArray = std::vector<T, LargePageAllocator<T>>;

struct CurveSet {
  std::vector<std::uint32_t> offsets{0};  // size curves()+1
  PointArray<Point3> positions;            // world units
  PointArray<double> arc_length;           // world units from the seed (signed backward)
  PointArray<double> speed;                // |v| at each point, field units
  PointArray<double> time;                 // integration time from the seed (signed backward)

  std::vector<Point3> seeds;               // per curve
  std::vector<Termination> termination;        // per curve: why its last point is last
  std::vector<Termination> termination_start;  // per curve: why its first point is first (seed if not traced back)

  std::size_t curves() const { return offsets.size() - 1; }
  std::size_t points() const { return positions.size(); }
  std::size_t begin(std::size_t c) const { return offsets[c]; }
  std::size_t end(std::size_t c) const { return offsets[c + 1]; }

  // Appends curve c of `other` (points and per-curve attributes).
  void append_curve(const CurveSet& other, std::size_t c);
  // Room for n points in all without reallocating the point arrays.
  void reserve_points(std::size_t n);
  // Removes every curve; the arrays keep their capacity.
  void clear();
  // Appends all curves of `other`.
  void append(const CurveSet& other);
};

}  // namespace flowscene

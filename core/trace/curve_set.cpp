#include "trace/curve_set.h"

namespace flowscene {

const char* to_string(Termination t) {
  switch (t) {
    case Termination::left_domain: return "left_domain";
    case Termination::low_speed: return "low_speed";
    case Termination::max_steps: return "max_steps";
    case Termination::max_length: return "max_length";
    case Termination::closed_loop: return "closed_loop";
    case Termination::too_close: return "too_close";
    case Termination::step_underflow: return "step_underflow";
    case Termination::stiff: return "stiff";
    case Termination::invalid_value: return "invalid_value";
    case Termination::seed_outside: return "seed_outside";
    case Termination::seed: return "seed";
  }
  return "unknown";
}

void CurveSet::append_curve(const CurveSet& other, std::size_t c) {
  // Range inserts (one copy per array) rather than a push_back per point: joining
  // 10,000 traced curves took a sixth of the tracing time point by point.
  const auto b = std::ptrdiff_t(other.begin(c)), e = std::ptrdiff_t(other.end(c));
  positions.insert(positions.end(), other.positions.begin() + b, other.positions.begin() + e);
  arc_length.insert(arc_length.end(), other.arc_length.begin() + b, other.arc_length.begin() + e);
  speed.insert(speed.end(), other.speed.begin() + b, other.speed.begin() + e);
  time.insert(time.end(), other.time.begin() + b, other.time.begin() + e);
  offsets.push_back(std::uint32_t(positions.size()));
  seeds.push_back(other.seeds[c]);
  termination.push_back(other.termination[c]);
  termination_start.push_back(other.termination_start[c]);
}

void CurveSet::reserve_points(std::size_t n) {
  positions.reserve(n), arc_length.reserve(n), speed.reserve(n), time.reserve(n);
}

void CurveSet::clear() {
  offsets.assign(1, 0);
  positions.clear(), arc_length.clear(), speed.clear(), time.clear();
  seeds.clear(), termination.clear(), termination_start.clear();
}

void CurveSet::append(const CurveSet& other) {
  const std::uint32_t base = std::uint32_t(positions.size());
  positions.insert(positions.end(), other.positions.begin(), other.positions.end());
  arc_length.insert(arc_length.end(), other.arc_length.begin(), other.arc_length.end());
  speed.insert(speed.end(), other.speed.begin(), other.speed.end());
  time.insert(time.end(), other.time.begin(), other.time.end());
  for (std::size_t c = 1; c < other.offsets.size(); ++c) offsets.push_back(base + other.offsets[c]);
  seeds.insert(seeds.end(), other.seeds.begin(), other.seeds.end());
  termination.insert(termination.end(), other.termination.begin(), other.termination.end());
  termination_start.insert(termination_start.end(), other.termination_start.begin(), other.termination_start.end());
}

}  // namespace flowscene

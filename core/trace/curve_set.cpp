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
  for (std::size_t i = other.begin(c); i < other.end(c); ++i) {
    positions.push_back(other.positions[i]);
    arc_length.push_back(other.arc_length[i]);
    speed.push_back(other.speed[i]);
    time.push_back(other.time[i]);
  }
  offsets.push_back(std::uint32_t(positions.size()));
  seeds.push_back(other.seeds[c]);
  termination.push_back(other.termination[c]);
  termination_start.push_back(other.termination_start[c]);
}

}  // namespace flowscene

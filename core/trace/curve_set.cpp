#include "trace/curve_set.h"

namespace flowscene {

const char* to_string(Termination t) {
  switch (t) {
    case Termination::left_domain: return "left_domain";
    case Termination::low_speed: return "low_speed";
    case Termination::max_steps: return "max_steps";
    case Termination::max_length: return "max_length";
    case Termination::invalid_value: return "invalid_value";
    case Termination::seed_outside: return "seed_outside";
  }
  return "unknown";
}

}  // namespace flowscene

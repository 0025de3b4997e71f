// `flowscene accuracy --out DIR`: error against run time for every integrator,
// written as DIR/accuracy.json (rows: field, integrator, setting, max_error,
// mean_error, evaluations, seconds) and DIR/accuracy.svg (work-precision plots).
#pragma once

#include <string>

namespace flowscene {

int run_accuracy(const std::string& out_dir, int seeds);

}  // namespace flowscene

// `flowscene trace`: streamlines of a field to CSV or VTK PolyData, with a JSON
// report (DESIGN.md: curves, points, steps, rejected_steps, evaluations, seconds,
// threads, termination counts) and, on request, each curve's estimated error.
#pragma once

#include <string>

namespace CLI {
class App;
}

namespace flowscene {

struct TraceArgs {
  std::string field;
  std::string seeds_csv, rake, grid, random, evenly;
  std::string integrator = "rk4", direction = "forward", parametrization = "arclength";
  double step = 0.01, rtol = 1e-6, atol = 1e-9;
  int max_steps = 2000;
  double max_length = 1e30, min_speed = 0;
  std::string out, report;
  bool error_estimate = false;
};

// Registers the subcommand's options on `app`; returns the subcommand.
CLI::App* add_trace_command(CLI::App& app, TraceArgs& args);

int run_trace(const TraceArgs& args);

}  // namespace flowscene

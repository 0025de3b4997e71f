// What a streamline trace takes and reports: integrator choice, steps, tolerances
// and limits (all lengths in world units), and the counters every trace returns.
#pragma once

#include <cstdint>
#include <string>

namespace flowscene {

enum class Integrator {
  euler,     // unit-speed Euler, x += h v/|v| (Li 2002, seed 001, sec. 4)
  rk4,       // classic Runge-Kutta 4, fixed step (Li 2003, seed 003, sec. 3.2.1)
  dopri5,    // Dormand-Prince 5(4), error control, dense output, stiffness detection
  cellface,  // step to the nearest cell face (seed 000, eqs. 1-3)
};
enum class TraceDirection { forward, backward, both };
enum class Parametrization {
  arc_length,  // geometric streamlines: dx/ds = v/|v|, steps are lengths
  time,        // pathline-style parameter: dx/dt = v, steps are times
};

const char* to_string(Integrator i);
// Parses "euler", "rk4", "dopri5", "cellface"; throws UsageError otherwise.
Integrator parse_integrator(const std::string& text);

struct TraceParams {
  Integrator integrator = Integrator::rk4;
  TraceDirection direction = TraceDirection::forward;
  Parametrization parametrization = Parametrization::arc_length;

  // Fixed-step methods: the step. dopri5: the first trial step (0 = choose from the
  // cell size). Arc length: world units, a fraction of a cell (0.25-0.5 cells is
  // accurate for trilinear fields); time: time units.
  double step = 0.01;
  double rtol = 1e-6;     // dopri5 relative tolerance per step
  double atol = 1e-9;     // dopri5 absolute tolerance per step, world units
  double min_step = 0;    // dopri5: below it the curve ends with step_underflow (0 = 1e-12 x domain size)
  double max_step = 0;    // dopri5: largest step (0 = 4 cells)
  double output_spacing = 0;  // dopri5: dense-output points so no segment is longer (world units; 0 = 1 cell)
  // dopri5 on grids: end steps at cell faces, where trilinear interpolation has a
  // kink. Needed for the error estimate to mean anything on real data; costs
  // evaluations on fields that are smooth across faces.
  bool stop_at_cell_faces = true;

  int max_steps = 2000;      // accepted steps per direction
  double max_length = 1e30;  // world units of arc length per direction
  // Field units; at or below it the curve ends with low_speed. 0 stops only at exact
  // zeros: geometric streamlines do not depend on magnitude (fields of 1e-30 trace
  // like fields of 1), and critical points are caught by the stall test.
  double min_speed = 0;

  bool detect_loops = true;  // end a curve that closes on itself, keeping one loop
};

struct TraceStats {
  long long steps = 0;           // accepted steps
  long long rejected_steps = 0;  // dopri5 steps rejected by error control or the boundary
  long long evaluations = 0;     // field samples
};

inline TraceStats& operator+=(TraceStats& a, const TraceStats& b) {
  a.steps += b.steps;
  a.rejected_steps += b.rejected_steps;
  a.evaluations += b.evaluations;
  return a;
}

}  // namespace flowscene

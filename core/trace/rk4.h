// Classic fourth-order Runge-Kutta streamlines with a fixed step (seed 003,
// sec. 3.2.1), parametrized by arc length.
//
// Tracing integrates the unit direction dx/ds = v/|v|, so `step` is a length in
// world units and curves are geometric (independent of speed). A good step is a
// fraction of a cell: 0.25-0.5 cells is accurate for trilinear fields.
// Every curve ends with a recorded Termination; with max_steps bounded no input
// can make tracing loop forever.
#pragma once

#include "field/field.h"
#include "trace/curve_set.h"
#include "util/progress.h"

#include <vector>

namespace flowscene {

struct TraceParams {
  double step = 0.01;        // world units of arc length per RK4 step (> 0)
  int max_steps = 2000;      // per direction
  double max_length = 1e30;  // world units of arc length per direction
  double min_speed = 1e-8;   // field units; below it the curve ends with low_speed
};

struct TraceStats {
  long long steps = 0;
  long long evaluations = 0;
};

// Traces one streamline forward from seed; appends it to `out` as a new curve.
TraceStats trace_rk4(const Field& field, Point3 seed, const TraceParams& params, CurveSet& out);

// Traces all seeds in parallel (TBB). The result is identical for any thread count:
// curve c comes from seeds[c].
CurveSet trace_rk4_all(const Field& field, const std::vector<Point3>& seeds, const TraceParams& params,
                       TraceStats* stats = nullptr, const ProgressCallback& progress = {});

}  // namespace flowscene

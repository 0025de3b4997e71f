// Error against run time for tracing: `flowscene accuracy`.
//
// Every integrator is swept over its step (Euler, RK4) or tolerance (dopri5) on
// fields with known answers: rigid rotation (exact circles) and a helix, compared
// with the exact curve at equal arc length; ABC flow and the tornado, compared
// with a dopri5 trace at rtol 1e-12 on the same interpolant. Each setting gives
// one row: its largest and mean distance to the answer, field evaluations and
// seconds, so users can pick the cheapest setting that meets their tolerance.
#pragma once

#include "trace/curve_set.h"
#include "util/progress.h"

#include <string>
#include <vector>

namespace flowscene {

struct AccuracyRow {
  std::string field;       // rotation, helix, abc, tornado
  std::string integrator;  // euler, rk4, dopri5, "dopri5 (no face stops)", cellface
  std::string setting;     // e.g. "h=0.25 cells", "rtol=1e-06", "faces"
  double setting_value = 0;  // h in cells, rtol, or 0
  double max_error = 0;      // world units
  double mean_error = 0;     // world units, over all points of all curves
  long long evaluations = 0;
  long long steps = 0;
  double seconds = 0;  // best of `repeats` wall-clock runs
};

// Distances between traced curves and a reference traced from the same seeds,
// taken at equal arc length over the arc length both curves share. The reference
// is interpolated by cubic Hermite pieces with tangents from its own points, so
// its interpolation adds O(h^3) (h: its point spacing), not the O(h^2 kappa) of
// straight chords. World units.
struct CurveErrors {
  std::vector<double> per_curve_max;  // largest distance along each curve
  double max = 0;                     // over all points
  double mean = 0;                    // over all compared points
};
CurveErrors compare_at_equal_arc_length(const CurveSet& traced, const CurveSet& reference);

struct AccuracyOptions {
  int seeds = 64;   // curves per field
  int repeats = 3;  // timing runs per setting; the fastest counts
};

std::vector<AccuracyRow> run_trace_accuracy(const AccuracyOptions& options, const ProgressCallback& progress = {});

// Field evaluations RK4 needs to reach `error` (max_error, or mean_error when
// `mean`) on `field`, by log-log interpolation between the two RK4 rows that
// bracket it; 0 if none do.
double rk4_evaluations_for_error(const std::vector<AccuracyRow>& rows, const std::string& field, double error,
                                 bool mean = false);

}  // namespace flowscene

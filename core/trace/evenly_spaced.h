// Evenly spaced streamlines in 3D: Jobard & Lefer's placement ("Creating evenly-
// spaced streamlines of arbitrary density", 1997) extended to three dimensions with
// a spatial hash, as seed 003 (sec. 3.2.2) does with its distance checking.
//
// A line grows until it comes within d_test of an accepted line (or ends for any
// other reason); lines shorter than min_length are dropped. New seeds are taken
// from accepted lines, every d_sep of arc length, offset by d_sep along four
// directions perpendicular to the line; a candidate within d_sep of any accepted
// line is skipped. Placement is sequential in a fixed order, so the result is the
// same for any thread count.
#pragma once

#include "field/field.h"
#include "trace/curve_set.h"
#include "trace/trace_params.h"
#include "util/progress.h"

namespace flowscene {

struct EvenlySpacedParams {
  double d_sep = 0.05;       // separation between lines, world units
  double d_test_ratio = 0.5;  // d_test = ratio * d_sep: how close a growing line may come
  double min_length_ratio = 2.0;  // lines shorter than ratio * d_sep are dropped
  int max_lines = 100000;
};

// params.direction is forced to both; the first seed is the domain's centre (or the
// nearest valid point of a coarse lattice when the centre is a critical point).
CurveSet trace_evenly_spaced(const Field& field, const TraceParams& params, const EvenlySpacedParams& placement,
                             TraceStats* stats = nullptr, const ProgressCallback& progress = {});

}  // namespace flowscene

// Streamline tracing: integrates a Field from seeds with the chosen integrator,
// forward, backward or both, and records why each curve ends.
//
// Every curve ends for a recorded Termination: leaving the domain (the last
// segment clipped exactly at the boundary), low speed, step or length limits, a
// closed loop (one loop kept), a placement test, step-size underflow, stiffness,
// or a NaN/Inf field value. max_steps bounds the work, so no input makes tracing
// loop forever. Backward parts carry negative arc length and time; a curve traced
// both ways runs from its backward end through the seed to its forward end.
#pragma once

#include "field/field.h"
#include "trace/curve_set.h"
#include "trace/trace_params.h"
#include "util/progress.h"

#include <functional>
#include <memory>
#include <vector>

namespace flowscene {

// Evenly spaced placement asks, for each new point, whether it is too close to
// other lines; returning true ends the curve with Termination::too_close.
using StopPredicate = std::function<bool(Point3)>;

// Traces streamlines one after another on one thread. Its path and loop-detection
// buffers keep their capacity from curve to curve, so tracing many curves with one
// tracer allocates (and faults in) nothing per curve once they have grown.
class StreamlineTracer {
 public:
  // How a curve's two directions are traced: one after the other, or on two
  // threads (util/helper_thread.h) when tracing one curve at a time is all there is
  // to do (evenly spaced placement), where TBB and the hardware allow two: the
  // field and too_close are then called from both threads at once. The curve is
  // the same either way.
  enum class Directions { one_after_another, in_parallel };

  // Throws UsageError for parameters no curve can be traced with.
  StreamlineTracer(const Field& field, const TraceParams& params,
                   Directions directions = Directions::one_after_another);
  ~StreamlineTracer();
  StreamlineTracer(const StreamlineTracer&) = delete;
  StreamlineTracer& operator=(const StreamlineTracer&) = delete;

  // Traces one streamline from seed and appends it to `out` as a new curve. With
  // directions in parallel, meanwhile() is called on this thread while the other
  // direction is still being traced, until it returns false (work that must not
  // change what too_close reads).
  TraceStats trace(Point3 seed, CurveSet& out, const StopPredicate& too_close = {},
                   const std::function<bool()>& meanwhile = {});

 private:
  struct Buffers;
  const Field& field_;
  const TraceParams params_;  // a copy: a tracer may outlive the caller's parameters
  std::unique_ptr<Buffers> buffers_;
};

// Traces one streamline from seed and appends it to `out` as a new curve.
TraceStats trace_streamline(const Field& field, Point3 seed, const TraceParams& params, CurveSet& out,
                            const StopPredicate& too_close = {});

// Traces all seeds in parallel (TBB). Curve c comes from seeds[c]; the result is
// byte-identical for any thread count.
CurveSet trace_streamlines(const Field& field, const std::vector<Point3>& seeds, const TraceParams& params,
                           TraceStats* stats = nullptr, const ProgressCallback& progress = {});

}  // namespace flowscene

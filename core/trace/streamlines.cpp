#include "trace/streamlines.h"

#include "trace/dopri5.h"
#include "util/errors.h"

#include <tbb/parallel_for.h>

#include <algorithm>
#include <atomic>
#include <cmath>
#include <mutex>
#include <optional>
#include <unordered_map>

namespace flowscene {

const char* to_string(Integrator i) {
  switch (i) {
    case Integrator::euler: return "euler";
    case Integrator::rk4: return "rk4";
    case Integrator::dopri5: return "dopri5";
    case Integrator::cellface: return "cellface";
  }
  return "unknown";
}

Integrator parse_integrator(const std::string& text) {
  for (Integrator i : {Integrator::euler, Integrator::rk4, Integrator::dopri5, Integrator::cellface})
    if (text == to_string(i)) return i;
  throw UsageError("unknown integrator '" + text + "' (known: euler, rk4, dopri5, cellface)");
}

namespace {

// One direction of one streamline, in tracing order from the seed.
struct Path {
  std::vector<Point3> points;
  std::vector<double> arc, speed, time;
  Termination end = Termination::max_steps;
};

// Finds where a curve comes back onto itself: each segment is hashed into the
// cells its box touches; a new point within `tol` of an old, similarly directed
// segment closes a loop. Seed 001 stops on re-entering a visited cell; this keeps
// the orbit instead and closes it exactly.
class LoopDetector {
 public:
  explicit LoopDetector(double cell) : cell_(cell > 0 ? cell : 1.0) {}

  void insert(const std::vector<Point3>& p, std::uint32_t j, double tol) {
    for_cells(p[j], p[j + 1], tol, [&](std::uint64_t key) { buckets_[key].push_back(j); });
  }

  // Is the newest point p.back() within tol of a segment at least `gap` segments
  // older, heading the same way? On success `closure` is the nearest point on it.
  bool closes(const std::vector<Point3>& p, const std::vector<double>& arc, double tol, Point3& closure) const {
    const std::size_t n = p.size() - 1;
    if (n < gap + 1) return false;
    const Point3 q = p[n];
    const Vec3 heading = normalize(p[n] - p[n - 1]);
    bool found = false;
    for_cells(q, q, tol, [&](std::uint64_t key) {
      auto it = buckets_.find(key);
      if (found || it == buckets_.end()) return;
      for (std::uint32_t j : it->second) {
        if (j + 1 + gap > n || arc[n] - arc[j + 1] < 20 * tol) continue;
        Vec3 seg = p[j + 1] - p[j];
        double len2 = dot(seg, seg);
        double t = len2 > 0 ? std::clamp(dot(q - p[j], seg) / len2, 0.0, 1.0) : 0.0;
        Point3 c = p[j] + seg * t;
        if (distance(c, q) < tol && len2 > 0 && dot(seg, heading) > 0.9 * std::sqrt(len2)) {
          closure = c;
          found = true;
          return;
        }
      }
    });
    return found;
  }

 private:
  static constexpr std::size_t gap = 8;

  template <typename F>
  void for_cells(Point3 a, Point3 b, double pad, F&& f) const {
    long lo[3], hi[3];
    for (int k = 0; k < 3; ++k) {
      lo[k] = long(std::floor((std::min(a[k], b[k]) - pad) / cell_));
      hi[k] = long(std::floor((std::max(a[k], b[k]) + pad) / cell_));
      if (hi[k] - lo[k] > 64) hi[k] = lo[k] + 64;  // a pathological segment: bound the work
    }
    for (long z = lo[2]; z <= hi[2]; ++z)
      for (long y = lo[1]; y <= hi[1]; ++y)
        for (long x = lo[0]; x <= hi[0]; ++x)
          f((std::uint64_t(x & 0x1fffff) << 42) | (std::uint64_t(y & 0x1fffff) << 21) | std::uint64_t(z & 0x1fffff));
  }

  double cell_;
  std::unordered_map<std::uint64_t, std::vector<std::uint32_t>> buckets_;
};

class DirectionTracer {
 public:
  DirectionTracer(const Field& field, const TraceParams& params, double sign, TraceStats& stats,
                  const StopPredicate& too_close)
      : field_(field), params_(params), sign_(sign), stats_(stats), too_close_(too_close) {
    const Bounds3 b = field.bounds();
    diagonal_ = std::max(length(b.extent()), 1e-300);
  }

  Path run(Point3 seed) {
    Path path;
    Derivative k1 = rhs(seed);
    if (k1.status == SampleStatus::outside) return finish(path, Termination::seed_outside);
    if (k1.status == SampleStatus::invalid) return finish(path, Termination::invalid_value);
    cell_ = field_.cell_size(seed);
    loops_.emplace(cell_);
    push(path, seed, k1.speed, 0.0);

    h_ = params_.step;
    if (params_.integrator == Integrator::dopri5 && !(h_ > 0)) h_ = 0.5 * cell_ * time_scale(k1);
    for (long long n = 0;; ++n) {
      if (k1.speed < params_.min_speed) return finish(path, Termination::low_speed);
      if (n >= params_.max_steps) return finish(path, Termination::max_steps);
      if (path.arc.back() >= params_.max_length) return finish(path, Termination::max_length);
      std::optional<Termination> end;
      switch (params_.integrator) {
        case Integrator::euler: end = fixed_step(path, k1, false); break;
        case Integrator::rk4: end = fixed_step(path, k1, true); break;
        case Integrator::dopri5: end = dopri5_step(path, k1); break;
        case Integrator::cellface: end = cellface_step(path, k1); break;
      }
      if (end) return finish(path, *end);
    }
  }

 private:
  // dx/ds = v/|v| (arc length) or dx/dt = v (time), signed for backward tracing.
  Derivative rhs(Point3 p) {
    ++stats_.evaluations;
    Sample s = field_.sample(p);
    if (s.status != SampleStatus::ok) return {{}, 0, s.status};
    double speed = length(s.v);
    Vec3 d = params_.parametrization == Parametrization::time ? s.v : (speed > 0 ? s.v / speed : Vec3{});
    return {d * sign_, speed, SampleStatus::ok};
  }

  // Converts a length into the integration parameter's unit at this point.
  double time_scale(const Derivative& k) const {
    return params_.parametrization == Parametrization::time ? 1.0 / std::max(k.speed, 1e-300) : 1.0;
  }

  static Path& finish(Path& path, Termination t) {
    path.end = t;
    return path;
  }

  // Appends a point reached by advancing the integration parameter by dparam. In
  // arc-length parametrization the parameter is the arc length itself (accurate to
  // the integrator's error; summing chords would lose O(h^3 kappa^2) per segment)
  // and time follows from dt = ds/|v|; in time parametrization the roles swap.
  void push(Path& path, Point3 p, double speed, double dparam) {
    if (path.points.empty()) {
      path.points.push_back(p), path.arc.push_back(0.0), path.speed.push_back(speed), path.time.push_back(0.0);
      return;
    }
    double ds = distance(path.points.back(), p), dt = dparam;
    if (params_.parametrization == Parametrization::arc_length) {
      ds = dparam;
      const double sa = path.speed.back(), sb = speed;
      dt = (sa > 0 && sb > 0) ? dparam * 0.5 * (1.0 / sa + 1.0 / sb) : 0.0;
    }
    path.arc.push_back(path.arc.back() + ds);
    path.time.push_back(path.time.back() + dt);
    path.points.push_back(p);
    path.speed.push_back(speed);
  }

  // The arc length a parameter step covers (for max_length): exact in arc-length
  // parametrization, the chord otherwise.
  double arc_of_step(Point3 a, Point3 b, double dparam) const {
    return params_.parametrization == Parametrization::arc_length ? dparam : distance(a, b);
  }

  // Adds a point after a step, applying max_length, placement and loop tests.
  std::optional<Termination> add_point(Path& path, Point3 q, double speed, double dparam) {
    const Point3 last = path.points.back();
    const double ds = arc_of_step(last, q, dparam);
    if (path.arc.back() + ds > params_.max_length && ds > 0) {
      double f = (params_.max_length - path.arc.back()) / ds;
      push(path, last + (q - last) * f, path.speed.back() + (speed - path.speed.back()) * f, dparam * f);
      return Termination::max_length;
    }
    if (too_close_ && too_close_(q)) return Termination::too_close;
    push(path, q, speed, dparam);
    if (params_.detect_loops && path.points.size() >= 2) {
      const double step = distance(last, q);
      const double tol = 0.01 * cell_ + 0.1 * step;
      Point3 closure;
      if (loops_->closes(path.points, path.arc, tol, closure)) {
        path.points.pop_back(), path.arc.pop_back(), path.speed.pop_back(), path.time.pop_back();
        push(path, closure, speed, step > 0 ? dparam * distance(last, closure) / step : 0.0);
        return Termination::closed_loop;
      }
      loops_->insert(path.points, std::uint32_t(path.points.size() - 2), tol);
    }
    return std::nullopt;
  }

  // Largest distance s <= max_len along unit u from p that stays inside the domain
  // (bisection on the field's own inside test; 60 halvings).
  Point3 clip_to_domain(Point3 p, Vec3 u, double max_len) {
    double lo = 0, hi = max_len;
    for (int it = 0; it < 60; ++it) {
      double mid = 0.5 * (lo + hi);
      ++stats_.evaluations;
      if (field_.sample(p + u * mid).status == SampleStatus::outside) hi = mid;
      else lo = mid;
    }
    return p + u * lo;
  }

  // Leaves along the current direction, clipped exactly at the boundary.
  Termination leave(Path& path, const Derivative& k1, double length_limit) {
    Point3 p = path.points.back();
    Point3 q = clip_to_domain(p, normalize(k1.d), length_limit);
    if (distance(p, q) > 0) {
      Sample s = field_.sample(q);
      ++stats_.evaluations;
      double speed = s.status == SampleStatus::ok ? length(s.v) : k1.speed;
      add_point(path, q, speed, distance(p, q) * time_scale(k1));
    }
    return Termination::left_domain;
  }

  // Euler (seed 001: x += h v/|v|) or classic RK4 (seed 003), fixed step h.
  std::optional<Termination> fixed_step(Path& path, Derivative& k1, bool rk4) {
    const Point3 p = path.points.back();
    const double h = h_;
    Vec3 dir = k1.d;
    if (rk4) {
      Derivative k2 = rhs(p + k1.d * (0.5 * h));
      Derivative k3 = k2.status == SampleStatus::ok ? rhs(p + k2.d * (0.5 * h)) : k2;
      Derivative k4 = k3.status == SampleStatus::ok ? rhs(p + k3.d * h) : k3;
      SampleStatus worst = k2.status != SampleStatus::ok ? k2.status : k3.status != SampleStatus::ok ? k3.status : k4.status;
      if (worst == SampleStatus::invalid) return Termination::invalid_value;
      if (worst == SampleStatus::outside) return leave(path, k1, h * length(k1.d));
      dir = (k1.d + 2.0 * k2.d + 2.0 * k3.d + k4.d) / 6.0;
    }
    const Point3 next = p + dir * h;
    Derivative kn = rhs(next);
    if (kn.status == SampleStatus::invalid) return Termination::invalid_value;
    if (kn.status == SampleStatus::outside) return leave(path, k1, h * length(dir));
    ++stats_.steps;
    auto end = add_point(path, next, kn.speed, h);
    k1 = kn;
    return end;
  }

  // Seed 000, eqs. 1-3: move along the local direction to the nearest face of the
  // current cell. The direction is the interpolated field at the point (the seed
  // takes the voxel's value; interpolating keeps the method consistent on coarse grids).
  std::optional<Termination> cellface_step(Path& path, Derivative& k1) {
    const Point3 p = path.points.back();
    const Vec3 u = normalize(k1.d);
    const Bounds3 cell = field_.cell_at(p, u);
    double exit = 1e300;
    int exit_axis = -1;
    for (int a = 0; a < 3; ++a) {
      if (u[a] == 0 || cell.max[a] == cell.min[a]) continue;
      double face = u[a] > 0 ? cell.max[a] : cell.min[a];
      double t = (face - p[a]) / u[a];
      if (t < exit) exit = std::max(t, 0.0), exit_axis = a;
    }
    const double tiny = 1e-9 * cell_;
    if (exit_axis < 0 || exit <= tiny) {
      // On a face already: outward means leaving; otherwise nudge into the next cell.
      ++stats_.evaluations;
      if (field_.sample(p + u * tiny).status == SampleStatus::outside) return Termination::left_domain;
      exit = exit_axis < 0 ? cell_ : tiny;
    }
    Point3 next = p + u * exit;
    if (exit_axis >= 0 && exit > tiny) {  // land exactly on the face
      double c[3] = {next.x, next.y, next.z};
      c[exit_axis] = u[exit_axis] > 0 ? cell.max[exit_axis] : cell.min[exit_axis];
      next = {c[0], c[1], c[2]};
    }
    Derivative kn = rhs(next);
    if (kn.status == SampleStatus::invalid) return Termination::invalid_value;
    if (kn.status == SampleStatus::outside) return leave(path, k1, exit);
    ++stats_.steps;
    auto end = add_point(path, next, kn.speed, exit * time_scale(k1));
    k1 = kn;
    return end;
  }

  // Dormand-Prince 5(4) with error control; dense output fills long steps.
  std::optional<Termination> dopri5_step(Path& path, Derivative& k1) {
    const Point3 p = path.points.back();
    const double scale = time_scale(k1);
    const double h_max = params_.max_step > 0 ? params_.max_step : 4.0 * cell_ * scale;
    const double h_min = params_.min_step > 0 ? params_.min_step : 1e-12 * diagonal_ * scale;
    const double clip_below = 0.05 * cell_ * scale;  // near the boundary, shrink to this then clip
    const double spacing = params_.output_spacing > 0 ? params_.output_spacing : cell_;
    RightHandSide f = [this](Point3 y) { return rhs(y); };
    bool rejected = false;
    h_ = std::min(h_, h_max);
    for (int attempt = 0; attempt < 200; ++attempt) {
      if (h_ < h_min) return Termination::step_underflow;
      Dopri5Attempt a = dopri5_attempt(f, p, k1, h_, params_.rtol, params_.atol);
      if (a.status == SampleStatus::invalid) return Termination::invalid_value;
      if (a.status == SampleStatus::outside) {
        if (h_ > clip_below) {
          h_ *= 0.25;
          ++stats_.rejected_steps;
          rejected = true;
          continue;
        }
        return leave(path, k1, h_ * length(k1.d));
      }
      if (a.error > 1.0) {
        h_ = dopri5_next_step(h_, a.error, true);
        ++stats_.rejected_steps;
        rejected = true;
        continue;
      }
      ++stats_.steps;
      const bool stiff = stiffness_.accepted(a.h_lambda);
      // Dense output so no output segment is longer than `spacing`.
      const double chord = distance(p, a.y1);
      const int pieces = std::clamp(int(std::ceil(chord / spacing)), 1, 64);
      const double h_used = h_;
      for (int m = 1; m <= pieces; ++m) {
        const double theta = double(m) / pieces;
        const Point3 q = m == pieces ? a.y1 : dopri5_dense(a, theta);
        const double speed = k1.speed + (a.k7.speed - k1.speed) * theta;
        auto end = add_point(path, q, speed, h_used / pieces);
        if (end) return end;
      }
      h_ = std::min(dopri5_next_step(h_, a.error, rejected), h_max);
      k1 = a.k7;
      if (stiff) return Termination::stiff;
      return std::nullopt;
    }
    return Termination::step_underflow;  // 200 rejections in a row: the step cannot be controlled
  }

  const Field& field_;
  const TraceParams& params_;
  const double sign_;
  TraceStats& stats_;
  const StopPredicate& too_close_;
  double diagonal_ = 1, cell_ = 1, h_ = 0;
  std::optional<LoopDetector> loops_;
  StiffnessDetector stiffness_;
};

}  // namespace

TraceStats trace_streamline(const Field& field, Point3 seed, const TraceParams& params, CurveSet& out,
                            const StopPredicate& too_close) {
  if (!(params.step > 0) && params.integrator != Integrator::dopri5 && params.integrator != Integrator::cellface)
    throw UsageError("streamline step must be positive");
  if (params.integrator == Integrator::dopri5 && !(params.rtol > 0 && params.atol >= 0))
    throw UsageError("dopri5 needs rtol > 0 and atol >= 0");
  TraceStats stats;
  Path forward, backward;
  const bool go_forward = params.direction != TraceDirection::backward;
  const bool go_backward = params.direction != TraceDirection::forward;
  if (go_forward) forward = DirectionTracer(field, params, +1.0, stats, too_close).run(seed);
  // A closed orbit traced forward is complete: tracing it backward would repeat it.
  if (go_backward && !(go_forward && forward.end == Termination::closed_loop))
    backward = DirectionTracer(field, params, -1.0, stats, too_close).run(seed);

  // Backward part reversed (negative arc length and time), then the forward part;
  // the seed appears once.
  const std::size_t nb = backward.points.size();
  for (std::size_t r = 0; r < nb; ++r) {
    std::size_t i = nb - 1 - r;
    if (i == 0 && !forward.points.empty()) break;
    out.positions.push_back(backward.points[i]);
    out.arc_length.push_back(-backward.arc[i]);
    out.speed.push_back(backward.speed[i]);
    out.time.push_back(-backward.time[i]);
  }
  for (std::size_t i = 0; i < forward.points.size(); ++i) {
    out.positions.push_back(forward.points[i]);
    out.arc_length.push_back(forward.arc[i]);
    out.speed.push_back(forward.speed[i]);
    out.time.push_back(forward.time[i]);
  }
  out.offsets.push_back(std::uint32_t(out.positions.size()));
  out.seeds.push_back(seed);
  if (go_forward && go_backward) {
    out.termination.push_back(forward.end);
    out.termination_start.push_back(forward.end == Termination::closed_loop ? Termination::seed : backward.end);
  } else if (go_forward) {
    out.termination.push_back(forward.end);
    out.termination_start.push_back(Termination::seed);
  } else {
    out.termination.push_back(Termination::seed);
    out.termination_start.push_back(backward.end);
  }
  return stats;
}

CurveSet trace_streamlines(const Field& field, const std::vector<Point3>& seeds, const TraceParams& params,
                           TraceStats* stats, const ProgressCallback& progress) {
  // Each seed traces into its own CurveSet; they are joined in seed order, so the
  // result does not depend on scheduling.
  std::vector<CurveSet> parts(seeds.size());
  std::vector<TraceStats> part_stats(seeds.size());
  std::atomic<std::size_t> done{0};
  std::mutex progress_mutex;
  tbb::parallel_for(tbb::blocked_range<std::size_t>(0, seeds.size()), [&](const auto& range) {
    for (std::size_t i = range.begin(); i != range.end(); ++i)
      part_stats[i] = trace_streamline(field, seeds[i], params, parts[i]);
    std::size_t now = done += range.size();
    if (progress) {
      std::lock_guard lock(progress_mutex);
      progress("trace", double(now) / double(seeds.size()));
    }
  });
  CurveSet all;
  TraceStats total;
  for (std::size_t i = 0; i < parts.size(); ++i) {
    all.append_curve(parts[i], 0);
    total += part_stats[i];
  }
  if (stats) *stats = total;
  return all;
}

}  // namespace flowscene

#include "trace/rk4.h"

#include <tbb/parallel_for.h>

#include <atomic>
#include <mutex>

namespace flowscene {

namespace {

// Unit direction of the field at p, or the status that stops the curve.
struct Direction {
  Vec3 d;
  double speed = 0;
  SampleStatus status = SampleStatus::ok;
};

Direction direction_at(const Field& field, Point3 p) {
  Sample s = field.sample(p);
  if (s.status != SampleStatus::ok) return {{}, 0, s.status};
  double speed = length(s.v);
  return {speed > 0 ? s.v / speed : Vec3{}, speed, SampleStatus::ok};
}

// Largest s in [0, h] with p + s*d still inside the domain, found by bisection on
// the field's own inside test; 60 halvings put the boundary point within h*1e-18.
Point3 clip_to_domain(const Field& field, Point3 p, Vec3 d, double h, long long& evaluations) {
  double lo = 0, hi = h;
  for (int it = 0; it < 60; ++it) {
    double mid = 0.5 * (lo + hi);
    ++evaluations;
    if (field.sample(p + d * mid).status == SampleStatus::outside) hi = mid;
    else lo = mid;
  }
  return p + d * lo;
}

}  // namespace

TraceStats trace_rk4(const Field& field, Point3 seed, const TraceParams& params, CurveSet& out) {
  TraceStats stats;
  out.seeds.push_back(seed);
  auto finish = [&](Termination t) {
    out.termination.push_back(t);
    out.offsets.push_back(std::uint32_t(out.positions.size()));
    return stats;
  };
  auto push = [&](Point3 p, double s, double speed) {
    out.positions.push_back(p);
    out.arc_length.push_back(s);
    out.speed.push_back(speed);
  };

  Direction k1 = direction_at(field, seed);
  ++stats.evaluations;
  if (k1.status == SampleStatus::outside) return finish(Termination::seed_outside);
  if (k1.status == SampleStatus::invalid) return finish(Termination::invalid_value);

  const double h = params.step;
  Point3 p = seed;
  double s = 0;
  push(p, s, k1.speed);
  for (int n = 0;; ++n) {
    if (k1.speed < params.min_speed) return finish(Termination::low_speed);
    if (n >= params.max_steps) return finish(Termination::max_steps);
    if (s >= params.max_length) return finish(Termination::max_length);

    // Classic RK4 on dx/ds = v/|v| (seed 003, sec. 3.2.1).
    Direction k2 = direction_at(field, p + k1.d * (0.5 * h));
    Direction k3 = k2.status == SampleStatus::ok ? direction_at(field, p + k2.d * (0.5 * h)) : k2;
    Direction k4 = k3.status == SampleStatus::ok ? direction_at(field, p + k3.d * h) : k3;
    stats.evaluations += 3;
    SampleStatus worst = k2.status != SampleStatus::ok ? k2.status
                         : k3.status != SampleStatus::ok ? k3.status
                                                         : k4.status;
    if (worst == SampleStatus::invalid) return finish(Termination::invalid_value);
    if (worst == SampleStatus::outside) {
      // Leave along the last valid direction, clipped exactly at the boundary.
      Point3 q = clip_to_domain(field, p, k1.d, h, stats.evaluations);
      Sample at = field.sample(q);
      ++stats.evaluations;
      push(q, s + distance(p, q), at.status == SampleStatus::ok ? length(at.v) : k1.speed);
      return finish(Termination::left_domain);
    }

    Vec3 dir = (k1.d + 2.0 * k2.d + 2.0 * k3.d + k4.d) / 6.0;
    double step_length = h;
    if (s + h > params.max_length) step_length = params.max_length - s;
    Point3 next = p + dir * step_length;
    Direction kn = direction_at(field, next);
    ++stats.evaluations;
    ++stats.steps;
    if (kn.status == SampleStatus::invalid) return finish(Termination::invalid_value);
    if (kn.status == SampleStatus::outside) {
      Point3 q = clip_to_domain(field, p, normalize(dir), step_length * length(dir), stats.evaluations);
      push(q, s + distance(p, q), k1.speed);
      return finish(Termination::left_domain);
    }
    s += step_length * length(dir);
    p = next;
    k1 = kn;
    push(p, s, k1.speed);
  }
}

CurveSet trace_rk4_all(const Field& field, const std::vector<Point3>& seeds, const TraceParams& params,
                       TraceStats* stats, const ProgressCallback& progress) {
  // Each seed traces into its own CurveSet; they are concatenated in seed order, so
  // the result does not depend on scheduling.
  std::vector<CurveSet> parts(seeds.size());
  std::vector<TraceStats> part_stats(seeds.size());
  std::atomic<std::size_t> done{0};
  std::mutex progress_mutex;
  tbb::parallel_for(tbb::blocked_range<std::size_t>(0, seeds.size()), [&](const auto& range) {
    for (std::size_t i = range.begin(); i != range.end(); ++i)
      part_stats[i] = trace_rk4(field, seeds[i], params, parts[i]);
    std::size_t now = done += range.size();
    if (progress) {
      std::lock_guard lock(progress_mutex);
      progress("trace", double(now) / double(seeds.size()));
    }
  });

  CurveSet all;
  TraceStats total;
  for (std::size_t i = 0; i < parts.size(); ++i) {
    const CurveSet& c = parts[i];
    for (std::size_t k = 0; k < c.points(); ++k) {
      all.positions.push_back(c.positions[k]);
      all.arc_length.push_back(c.arc_length[k]);
      all.speed.push_back(c.speed[k]);
    }
    all.offsets.push_back(std::uint32_t(all.positions.size()));
    all.seeds.push_back(c.seeds[0]);
    all.termination.push_back(c.termination[0]);
    total.steps += part_stats[i].steps;
    total.evaluations += part_stats[i].evaluations;
  }
  if (stats) *stats = total;
  return all;
}

}  // namespace flowscene

#include "trace/streamlines.h"

#include "field/curvilinear_grid.h"
#include "field/uniform_grid.h"
#include "trace/dopri5.h"
#include "util/errors.h"
#include "util/floor_int.h"
#include "util/helper_thread.h"

#include <tbb/parallel_for.h>

#include <algorithm>
#include <atomic>
#include <climits>
#include <cstdint>
#include <cmath>
#include <mutex>
#include <optional>
#include <system_error>
#include <utility>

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

  // Empties the path for the next curve; the arrays keep their capacity.
  void clear() {
    points.clear(), arc.clear(), speed.clear(), time.clear();
    end = Termination::max_steps;
  }
};

// Finds where a curve comes back onto itself. Segments are hashed by midpoint on a
// lattice at least twice as coarse as the longest expected segment, so a segment
// within `tol` of a point is always in one of the point's 27 neighbouring cells. A
// new point within `tol` of an old, similarly directed segment closes a loop. Seed
// 001 stops on re-entering a visited cell; this keeps the orbit and closes it
// exactly.
class LoopDetector {
 public:
  LoopDetector() { slots_.resize(64); }

  // Starts an empty table for a new curve with lattice cell `cell`. Only the
  // slots the last curve used are cleared, and the arrays keep their capacity, so
  // a tracer that reuses one detector allocates nothing per curve.
  void reset(double cell) {
    cell_ = cell > 0 ? cell : 1.0;
    inv_cell_ = 1.0 / cell_;
    for (std::uint32_t i : occupied_) slots_[i] = Slot{};
    occupied_.clear(), nodes_.clear();
    for (int a = 0; a < 3; ++a) lo_[a] = LONG_MAX, hi_[a] = LONG_MIN;
  }

  // A segment joins the table only once it can close a loop: when the point after
  // next is checked it is at least 9 segments old (j + 9 <= n, as closes() has
  // always required). The newest segments, which share the curve's cells, then
  // never lengthen a lookup's chains.
  static constexpr std::size_t min_age = 7;

  // Records the segment that has just become old enough, if any; call once per new point.
  void advance(const std::vector<Point3>& p) {
    if (p.size() < min_age + 2) return;
    const std::uint32_t j = std::uint32_t(p.size() - 2 - min_age);
    const Point3 m = p[j] + (p[j + 1] - p[j]) * 0.5;
    const double u[3] = {m.x * inv_cell_, m.y * inv_cell_, m.z * inv_cell_};
    // A curve crosses a lattice cell in two steps or more: the segment after the
    // newest run's last one, in the same cell, lengthens that run (the head of
    // the cell's chain) instead of hashing. (The cell holds u where floor(u) is
    // its corner: corner <= u < corner + 1, exact for integer corners.)
    if (!nodes_.empty() && nodes_.back().last + 1 == j && u[0] >= last_corner_[0] && u[0] < last_corner_[0] + 1 &&
        u[1] >= last_corner_[1] && u[1] < last_corner_[1] + 1 && u[2] >= last_corner_[2] && u[2] < last_corner_[2] + 1) {
      ++nodes_.back().last;
      return;
    }
    const long c[3] = {floor_int<long>(u[0]), floor_int<long>(u[1]), floor_int<long>(u[2])};
    const std::uint64_t key = pack(c[0], c[1], c[2]);
    if (2 * (occupied_.size() + 1) > slots_.size()) grow();
    for (int a = 0; a < 3; ++a) lo_[a] = std::min(lo_[a], c[a]), hi_[a] = std::max(hi_[a], c[a]);
    const std::size_t i = find(key);
    Slot& slot = slots_[i];
    if (slot.head == 0) occupied_.push_back(std::uint32_t(i));
    nodes_.push_back({j, j, slot.head});
    slot.head = std::uint32_t(nodes_.size());
    for (int a = 0; a < 3; ++a) last_corner_[a] = double(c[a]);
  }

  // Is the newest point p.back() within tol of a stored (old enough) segment,
  // heading the same way? On success `closure` is the nearest point on it
  // and `segment` its index. tolerance() gives tol; it and the heading are worked
  // out only once a stored segment is met (a square root, and a square root and
  // three divisions, that most steps never need).
  template <typename Tolerance>
  bool closes(const std::vector<Point3>& p, const std::vector<double>& arc, const Tolerance& tolerance,
              Point3& closure, std::size_t& segment) const {
    const std::size_t n = p.size() - 1;
    const Point3 q = p[n];
    // The cell is at least twice the longest segment and tol is below half a cell,
    // so a segment within tol of q has its midpoint within one cell of q on every
    // axis: in the 2x2x2 block of cells nearest q.
    long base[3];
    for (int a = 0; a < 3; ++a) {
      const double u = q[a] * inv_cell_;
      const long cell = floor_int<long>(u);
      base[a] = cell - (u - double(cell) < 0.5 ? 1 : 0);
      // No stored midpoint in the block's cells on this axis: nothing to look up.
      if (base[a] + 1 < lo_[a] || base[a] > hi_[a]) return false;
    }
    double tol = -1;
    Vec3 heading;
    bool have_heading = false;
    for (long dz = 0; dz <= 1; ++dz)
      for (long dy = 0; dy <= 1; ++dy)
        for (long dx = 0; dx <= 1; ++dx) {
          const Slot* slot = lookup(pack(base[0] + dx, base[1] + dy, base[2] + dz));
          if (!slot) continue;
          // Runs newest first, and a run's segments newest first: the order in
          // which they joined the cell.
          for (std::uint32_t node = slot->head; node != 0; node = nodes_[node - 1].next)
            for (std::uint32_t j = nodes_[node - 1].last + 1; j-- > nodes_[node - 1].first;) {
              if (tol < 0) tol = tolerance();
              if (arc[n] - arc[j + 1] < 20 * tol) continue;
              Vec3 seg = p[j + 1] - p[j];
              double len2 = dot(seg, seg);
              if (!(len2 > 0)) continue;
              // Far from q: |q - p[j]| >= sqrt2 (|seg| + tol), so the distance to
              // the segment is at least 1.4 tol, well past any rounding. Most
              // segments met are the curve's own recent ones, a few cells back.
              const Vec3 w = q - p[j];
              if (dot(w, w) > 4 * (len2 + tol * tol)) continue;
              double t = std::clamp(dot(w, seg) / len2, 0.0, 1.0);
              Point3 c = p[j] + seg * t;
              if (!(distance(c, q) < tol)) continue;
              if (!have_heading) heading = normalize(p[n] - p[n - 1]), have_heading = true;
              if (dot(seg, heading) > 0.9 * std::sqrt(len2)) {
                closure = c;
                segment = j;
                return true;
              }
            }
          }
    return false;
  }

 private:
  // Open addressing (linear probing) from cell key to a chain of segments held in
  // one vector: no allocation per segment, which a map of vectors would cost.
  struct Slot {
    std::uint64_t key = 0;
    std::uint32_t head = 0;  // 1-based index into nodes_, 0 = empty slot
  };
  // A run of consecutive segments first..last whose midpoints share the cell.
  struct Node {
    std::uint32_t first, last;
    std::uint32_t next;  // 1-based, 0 = end of chain
  };

  static std::uint64_t pack(long x, long y, long z) {
    return (std::uint64_t(x & 0x1fffff) << 42) | (std::uint64_t(y & 0x1fffff) << 21) | std::uint64_t(z & 0x1fffff);
  }
  // Fibonacci hashing: the product's top bits, which every bit of the key reaches.
  // (Its low bits never see x, which sits in the key's top bits: cells along x
  // then all fell into one run of slots.)
  std::size_t hash(std::uint64_t k) const { return std::size_t((k * 0x9E3779B97F4A7C15ull) >> hash_shift_); }

  // The slot of key k: its own, or the empty one where it belongs.
  std::size_t find(std::uint64_t k) {
    const std::size_t mask = slots_.size() - 1;
    for (std::size_t i = hash(k) & mask;; i = (i + 1) & mask)
      if (slots_[i].head == 0 || slots_[i].key == k) {
        slots_[i].key = k;
        return i;
      }
  }
  const Slot* lookup(std::uint64_t k) const {
    const std::size_t mask = slots_.size() - 1;
    for (std::size_t i = hash(k) & mask;; i = (i + 1) & mask) {
      if (slots_[i].head == 0) return nullptr;
      if (slots_[i].key == k) return &slots_[i];
    }
  }
  void grow() {
    std::vector<Slot> old(slots_.size() * 2);
    old.swap(slots_);
    --hash_shift_;
    occupied_.clear();
    for (const Slot& s : old)
      if (s.head != 0) {
        const std::size_t i = find(s.key);
        slots_[i].head = s.head;
        occupied_.push_back(std::uint32_t(i));
      }
  }

  double cell_ = 1.0, inv_cell_ = 1.0;
  int hash_shift_ = 64 - 6;  // 64 - log2(slots_.size())
  std::vector<Slot> slots_;
  std::vector<Node> nodes_;
  std::vector<std::uint32_t> occupied_;  // indices of the slots in use: their count, and what reset() clears
  double last_corner_[3] = {0, 0, 0};    // the cell of the newest run (nodes_.back()), in cells
  // The box of cells holding stored midpoints (empty while lo_ > hi_).
  long lo_[3] = {LONG_MAX, LONG_MAX, LONG_MAX}, hi_[3] = {LONG_MIN, LONG_MIN, LONG_MIN};
};

// One direction of one streamline. FieldT is the concrete field type when it is
// known (UniformGrid: sampling inlines, no virtual call per stage) or Field.
template <typename FieldT>
class DirectionTracer {
 public:
  DirectionTracer(const FieldT& field, const TraceParams& params, double sign, TraceStats& stats,
                  const StopPredicate& too_close, LoopDetector& loops)
      : field_(field), params_(params), sign_(sign), total_(stats), too_close_(too_close), loops_(loops) {
    const Bounds3 b = field.bounds();
    diagonal_ = std::max(length(b.extent()), 1e-300);
    // Uniform and rectilinear grids: the domain is the bounding box and cells are
    // boxes, which cell-face stops and exact boundary clipping rely on.
    box_cells_ = field.kind() == GridKind::uniform || field.kind() == GridKind::rectilinear;
    // Analytic fields are defined on their bounding box too.
    box_domain_ = box_cells_ || field.kind() == GridKind::analytic;
  }
  ~DirectionTracer() { total_ += stats_; }
  DirectionTracer(const DirectionTracer&) = delete;
  DirectionTracer& operator=(const DirectionTracer&) = delete;

  // Traces into `path`, which must be empty.
  void run(Point3 seed, Path& path) {
    if (!start(seed, path)) return;
    Rk4Step rk4;
    for (;;) {
      if (stop_at_limit(path)) return;
      if (params_.integrator == Integrator::rk4) {
        begin_rk4(path, rk4);
        for (int stage = 0; stage < Rk4Step::stages; ++stage) rk4_stage(stage, rk4);
        if (end_rk4(path, rk4)) return;
        continue;
      }
      std::optional<Termination> end;
      switch (params_.integrator) {
        case Integrator::euler: end = euler_step(path); break;
        case Integrator::rk4: break;  // above
        case Integrator::dopri5: end = dopri5_step(path, k1_); break;
        case Integrator::cellface: end = cellface_step(path, k1_); break;
      }
      if (after_step(path, end)) return;
    }
  }

  // The curve's first point, into empty `path`; false when the curve ends there.
  bool start(Point3 seed, Path& path) {
    const std::size_t expected = std::size_t(std::min(params_.max_steps, 256)) + 2;
    path.points.reserve(expected), path.arc.reserve(expected), path.speed.reserve(expected), path.time.reserve(expected);
    k1_ = rhs(seed);
    if (k1_.status == SampleStatus::outside) return finish(path, Termination::seed_outside), false;
    if (k1_.status == SampleStatus::invalid) return finish(path, Termination::invalid_value), false;
    cell_ = field_.cell_size(seed);
    expected_segment_length_ = expected_segment(k1_);
    loops_.reset(2.0 * std::max(cell_, expected_segment_length_));
    push(path, seed, k1_.speed, 0.0);

    h_ = params_.step;
    if (params_.integrator == Integrator::dopri5 && !(h_ > 0)) h_ = 0.5 * cell_length_along(seed, k1_.d) * time_scale(k1_);
    return true;
  }

  // Tests the limits checked before every step; true when one has ended the curve.
  bool stop_at_limit(Path& path) const {
    if (k1_.speed <= params_.min_speed) return finish(path, Termination::low_speed), true;
    if (steps_taken_ >= params_.max_steps) return finish(path, Termination::max_steps), true;
    // Summed steps can fall short of max_length by a rounding error; a step that
    // short would add a point on top of the last one.
    if (path.arc.back() >= params_.max_length - 1e-9 * cell_) return finish(path, Termination::max_length), true;
    return false;
  }

  // An RK4 step (seed 003, sec. 3.2.1) in four dependent field samples, taken
  // stage by stage so that a lockstep tracer can interleave the stages of several
  // curves (LockstepTracer below): the arithmetic and its order are the same
  // either way, and so are the bits.
  struct Rk4Step {
    static constexpr int stages = 4;
    Point3 p;
    double h = 0;
    Derivative k2, k3, k4, kn;
    Vec3 dir;
    double dir_length = 0;  // |dir|, read by the stuck test and the step
    bool stuck = false;     // the 15th disagreeing step in a row: ends before kn is sampled
  };

  void begin_rk4(const Path& path, Rk4Step& s) const {
    s.p = path.points.back();
    s.h = capped_step(path, h_);
    s.stuck = false;
  }

  // Stage 0 samples k2, 1 k3, 2 k4 and 3 the next point's k1 (kn). A stage after
  // a failed sample copies that sample's status forward.
  [[gnu::always_inline]] void rk4_stage(int stage, Rk4Step& s) {
    switch (stage) {
      case 0:
        // The cells the curve reaches in about three steps, fetched while these
        // stages compute: on a large grid a curve that enters a new cell row
        // otherwise waits for memory.
        if constexpr (requires { field_.prefetch(s.p); }) field_.prefetch(s.p + k1_.d * (3.0 * s.h));
        s.k2 = rhs(s.p + k1_.d * (0.5 * s.h));
        return;
      case 1: s.k3 = s.k2.status == SampleStatus::ok ? rhs(s.p + s.k2.d * (0.5 * s.h)) : s.k2; return;
      case 2: s.k4 = s.k3.status == SampleStatus::ok ? rhs(s.p + s.k3.d * s.h) : s.k3; return;
      default:
        if (s.k4.status != SampleStatus::ok) return;
        s.dir = (k1_.d + 2.0 * s.k2.d + 2.0 * s.k3.d + s.k4.d) / 6.0;
        // In arc length the stages are unit vectors; when their average is short they
        // disagree: the step is too long for how fast the field turns here. 15 such
        // steps in a row end the curve (it would otherwise crawl at a fraction of h a
        // step): at a critical point, or stiff.
        s.dir_length = length(s.dir);
        s.stuck = params_.parametrization == Parametrization::arc_length && s.dir_length < 0.5 &&
                  disagreeing_steps_ + 1 >= 15;
        if (!s.stuck) s.kn = rhs(s.p + s.dir * s.h);
        return;
    }
  }

  // Applies a sampled RK4 step; true when the curve has ended.
  bool end_rk4(Path& path, const Rk4Step& s) { return after_step(path, rk4_result(path, s)); }

  // Counts a step and applies the stall test; true when the curve has ended.
  bool after_step(Path& path, std::optional<Termination> end) {
    ++steps_taken_;
    if (end) return finish(path, *end), true;
    if (stalled(path)) return finish(path, classify_stuck(path.points.back())), true;
    return false;
  }

 private:
  // dx/ds = v/|v| (arc length) or dx/dt = v (time), signed for backward tracing.
  [[gnu::always_inline]] Derivative rhs(Point3 p) {
    ++stats_.evaluations;
    Sample s = field_.sample(p);
    if (s.status != SampleStatus::ok) return {{}, 0, s.status};
    const double speed = length(s.v);
    if (params_.parametrization == Parametrization::time) return {s.v * sign_, speed, SampleStatus::ok};
    if (!(speed > 0)) return {Vec3{} * sign_, speed, SampleStatus::ok};
    // The sign folded into the scale: the same bits as scaling and then negating,
    // one multiplication fewer in the chain of dependent stages.
    return {s.v * (sign_ * (1.0 / speed)), speed, SampleStatus::ok};
  }

  // Converts a length into the integration parameter's unit at this point.
  double time_scale(const Derivative& k) const {
    return params_.parametrization == Parametrization::time ? 1.0 / std::max(k.speed, 1e-300) : 1.0;
  }

  static void finish(Path& path, Termination t) { path.end = t; }

  // Appends a point reached by advancing the integration parameter by dparam. In
  // arc-length parametrization the parameter is the arc length itself (accurate to
  // the integrator's error; summing chords would lose O(h^3 kappa^2) per segment)
  // and time follows from dt = ds/|v|; in time parametrization the roles swap.
  void push(Path& path, Point3 p, double speed, double dparam) {
    if (path.points.empty()) {
      path.points.push_back(p), path.arc.push_back(0.0), path.speed.push_back(speed), path.time.push_back(0.0);
      return;
    }
    double ds = dparam, dt = dparam;
    if (params_.parametrization == Parametrization::time) {
      ds = distance(path.points.back(), p);
    } else {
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

  // How far one travels along d to cross the cell at p: on stretched grids this is
  // the spacing that matters for the step, not the smallest spacing of the cell.
  double cell_length_along(Point3 p, Vec3 d) const {
    const Vec3 u = normalize(d);
    const Bounds3 c = field_.cell_at(p, u);
    double len = 1e300;
    for (int a = 0; a < 3; ++a) {
      double extent = c.max[a] - c.min[a];
      if (extent > 0 && std::fabs(u[a]) > 1e-12) len = std::min(len, extent / std::fabs(u[a]));
    }
    return len < 1e300 ? len : cell_;
  }

  // The first theta in (0, 1] at which the step's dense output leaves `cell`
  // (1 when it stays inside until the end), to 1e-6 by bisection.
  static double first_exit(const Dopri5Attempt& a, const Bounds3& cell) {
    auto inside = [&](Point3 q) {
      for (int k = 0; k < 3; ++k) {
        const double pad = 1e-9 * (cell.max[k] - cell.min[k]);
        if (q[k] < cell.min[k] - pad || q[k] > cell.max[k] + pad) return false;
      }
      return true;
    };
    double lo = 0, hi = 1;
    bool out = false;
    for (double theta : {0.25, 0.5, 0.75, 0.95}) {
      if (!inside(dopri5_dense(a, theta))) {
        hi = theta;
        out = true;
        break;
      }
      lo = theta;
    }
    if (!out) return 1.0;
    while (hi - lo > 1e-6) {
      double mid = 0.5 * (lo + hi);
      (inside(dopri5_dense(a, mid)) ? lo : hi) = mid;
    }
    return hi;
  }

  // Distance along d from p to the face through which it leaves the current cell.
  double distance_to_exit(Point3 p, Vec3 d) const {
    const Vec3 u = normalize(d);
    const Bounds3 cell = field_.cell_at(p, u);
    double exit = 1e300;
    for (int a = 0; a < 3; ++a) {
      if (u[a] == 0 || cell.max[a] == cell.min[a]) continue;
      exit = std::min(exit, std::max(0.0, ((u[a] > 0 ? cell.max[a] : cell.min[a]) - p[a]) / u[a]));
    }
    return exit;
  }

  // The longest segment a step is expected to make, world units.
  double expected_segment(const Derivative& k1) const {
    const double speed_factor = params_.parametrization == Parametrization::time ? k1.speed : 1.0;
    switch (params_.integrator) {
      case Integrator::dopri5: return params_.output_spacing > 0 ? params_.output_spacing : cell_;
      case Integrator::cellface: return 1.8 * cell_;
      default: return params_.step * speed_factor;
    }
  }

  // A curve that has gone nowhere over its last 16 steps is stuck (classify_stuck
  // says why). In arc length the speed never reaches zero at a critical point, so
  // speed alone would not stop it.
  static bool stalled(const Path& path) {
    const std::size_t n = path.points.size();
    if (n < 17) return false;
    const double travelled = path.arc[n - 1] - path.arc[n - 17];
    return travelled > 0 && distance(path.points[n - 1], path.points[n - 17]) < 0.25 * travelled;
  }

  // Stuck at p: near a critical point, or on a field too stiff for the step? One
  // Newton step on v = 0 with the Jacobian from central differences, (J^T J + eps)
  // x = J^T v (least squares, so planar fields with a zero row work), estimates the
  // distance to the nearest zero: within a few steps it is a critical point (a
  // sink, a saddle's stable manifold); farther, the field is stiff for this step.
  Termination classify_stuck(Point3 p) {
    const double delta = 0.01 * cell_;
    Vec3 cols[3];
    const Vec3 unit[3] = {{1, 0, 0}, {0, 1, 0}, {0, 0, 1}};
    Sample s0 = field_.sample(p);
    ++stats_.evaluations;
    if (s0.status != SampleStatus::ok) return Termination::low_speed;
    for (int a = 0; a < 3; ++a) {
      Sample plus = field_.sample(p + unit[a] * delta), minus = field_.sample(p - unit[a] * delta);
      stats_.evaluations += 2;
      Point3 lo = minus.status == SampleStatus::ok ? p - unit[a] * delta : p;
      Point3 hi = plus.status == SampleStatus::ok ? p + unit[a] * delta : p;
      Vec3 vlo = minus.status == SampleStatus::ok ? minus.v : s0.v, vhi = plus.status == SampleStatus::ok ? plus.v : s0.v;
      double span = distance(lo, hi);
      cols[a] = span > 0 ? (vhi - vlo) / span : Vec3{};
    }
    // Normal equations of J x = v, J's columns cols[0..2].
    double m[3][3], r[3];
    double trace = 0;
    for (int i = 0; i < 3; ++i) {
      for (int j = 0; j < 3; ++j) m[i][j] = dot(cols[i], cols[j]);
      r[i] = dot(cols[i], s0.v);
      trace += m[i][i];
    }
    if (!(trace > 0)) return Termination::low_speed;  // a locally constant field that does not move us
    for (int i = 0; i < 3; ++i) m[i][i] += 1e-12 * trace;
    // Cholesky solve of the symmetric positive definite 3x3 system.
    double l[3][3] = {};
    for (int i = 0; i < 3; ++i)
      for (int j = 0; j <= i; ++j) {
        double sum = m[i][j];
        for (int k = 0; k < j; ++k) sum -= l[i][k] * l[j][k];
        l[i][j] = i == j ? std::sqrt(std::max(sum, 1e-300)) : sum / l[j][j];
      }
    double y[3], x[3];
    for (int i = 0; i < 3; ++i) {
      double sum = r[i];
      for (int k = 0; k < i; ++k) sum -= l[i][k] * y[k];
      y[i] = sum / l[i][i];
    }
    for (int i = 2; i >= 0; --i) {
      double sum = y[i];
      for (int k = i + 1; k < 3; ++k) sum -= l[k][i] * x[k];
      x[i] = sum / l[i][i];
    }
    const double to_zero = std::sqrt(x[0] * x[0] + x[1] * x[1] + x[2] * x[2]);
    const double step = std::max(expected_segment_length_, cell_);
    return to_zero < 4.0 * step ? Termination::low_speed : Termination::stiff;
  }

  // In arc-length parametrization a step never overshoots max_length: the last
  // step is shortened to end on it exactly (time parametrization clips linearly).
  double capped_step(const Path& path, double h) const {
    if (params_.parametrization != Parametrization::arc_length) return h;
    const double remaining = params_.max_length - path.arc.back();
    return remaining > 0 ? std::min(h, remaining) : h;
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
      const auto tolerance = [&] { return 0.01 * cell_ + 0.1 * distance(last, q); };
      Point3 closure;
      std::size_t segment = 0;
      // A "loop" of fewer than 16 steps is a curve stuck at a critical point or on
      // a stiff field, not an orbit: the stall test names those.
      if (loops_.closes(path.points, path.arc, tolerance, closure, segment) &&
          path.arc.back() - path.arc[segment] >= 16 * ds) {
        // Back on the seed's own segment: close exactly at the seed, one full turn.
        if (segment == 0) closure = path.points.front();
        path.points.pop_back(), path.arc.pop_back(), path.speed.pop_back(), path.time.pop_back();
        const double step = distance(last, q);
        push(path, closure, speed, step > 0 ? dparam * distance(last, closure) / step : 0.0);
        return Termination::closed_loop;
      }
      loops_.advance(path.points);
    }
    return std::nullopt;
  }

  // Largest distance s <= max_len along unit u from p that stays inside the domain.
  // Grids' and formulas' domains are their bounding boxes: the exit is a slab intersection.
  // Other fields answer only "inside or not": bisection on that (60 halvings).
  Point3 clip_to_domain(Point3 p, Vec3 u, double max_len) {
    if (box_domain_) {
      const Bounds3 b = field_.bounds();
      double exit = max_len;
      for (int a = 0; a < 3; ++a) {
        if (u[a] > 0) exit = std::min(exit, (b.max[a] - p[a]) / u[a]);
        else if (u[a] < 0) exit = std::min(exit, (b.min[a] - p[a]) / u[a]);
      }
      exit = std::max(exit, 0.0);
      Point3 q = p + u * exit;
      // Land on the face exactly, never a rounding error outside it.
      double c[3] = {std::clamp(q.x, b.min.x, b.max.x), std::clamp(q.y, b.min.y, b.max.y),
                     std::clamp(q.z, b.min.z, b.max.z)};
      return {c[0], c[1], c[2]};
    }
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

  // What a sampled RK4 step adds to the path, and how the curve ends if it does.
  std::optional<Termination> rk4_result(Path& path, const Rk4Step& s) {
    const SampleStatus worst = s.k2.status != SampleStatus::ok   ? s.k2.status
                               : s.k3.status != SampleStatus::ok ? s.k3.status
                                                                 : s.k4.status;
    if (worst == SampleStatus::invalid) return Termination::invalid_value;
    if (worst == SampleStatus::outside) return leave(path, k1_, s.h * length(k1_.d));
    if (s.stuck) return classify_stuck(s.p);
    if (params_.parametrization == Parametrization::arc_length && s.dir_length < 0.5) ++disagreeing_steps_;
    else disagreeing_steps_ = 0;
    return take_step(path, s.p + s.dir * s.h, s.kn, s.h, s.dir_length);
  }

  // Unit-speed Euler, fixed step h (seed 001: x += h v/|v|).
  std::optional<Termination> euler_step(Path& path) {
    const Point3 p = path.points.back();
    const double h = capped_step(path, h_);
    const Point3 next = p + k1_.d * h;
    return take_step(path, next, rhs(next), h, length(k1_.d));
  }

  // Moves to `next`, where the field sampled as kn, after a fixed step h whose
  // direction had length dir_length.
  std::optional<Termination> take_step(Path& path, Point3 next, const Derivative& kn, double h, double dir_length) {
    if (kn.status == SampleStatus::invalid) return Termination::invalid_value;
    if (kn.status == SampleStatus::outside) return leave(path, k1_, h * dir_length);
    ++stats_.steps;
    auto end = add_point(path, next, kn.speed, h);
    k1_ = kn;
    return end;
  }

  // Seed 000, eqs. 1-3: move along the local direction to the nearest face of the
  // current cell. The direction is the interpolated field at the point (the seed
  // takes the voxel's value; interpolating keeps the method consistent on coarse grids).
  std::optional<Termination> cellface_step(Path& path, Derivative& k1) {
    const Point3 p = path.points.back();
    const Vec3 u = normalize(k1.d);
    double exit = 1e300;
    int exit_axis = -1;
    Bounds3 cell;
    if constexpr (requires { field_.distance_to_cell_face(p, u); }) {
      // Warped cells: the nearest face of the hexahedron ahead (exit_axis 3: landed
      // by the distance alone, no axis to snap).
      const auto d = field_.distance_to_cell_face(p, u);
      if (d) exit = *d < 1e300 ? *d : 0.0, exit_axis = 3;  // none ahead: nudged below
    } else {
      cell = field_.cell_at(p, u);
      for (int a = 0; a < 3; ++a) {
        if (u[a] == 0 || cell.max[a] == cell.min[a]) continue;
        double face = u[a] > 0 ? cell.max[a] : cell.min[a];
        double t = (face - p[a]) / u[a];
        if (t < exit) exit = std::max(t, 0.0), exit_axis = a;
      }
    }
    const double tiny = 1e-9 * cell_;
    if (exit_axis < 0 || exit <= tiny) {
      // On a face already: outward means leaving; otherwise nudge into the next cell.
      ++stats_.evaluations;
      if (field_.sample(p + u * tiny).status == SampleStatus::outside) return Termination::left_domain;
      exit = exit_axis < 0 ? cell_ : tiny;
    }
    Point3 next = p + u * exit;
    if (exit_axis >= 0 && exit_axis < 3 && exit > tiny) {  // land exactly on the face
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
    // Lengths scale with the cell along the direction of travel (stretched grids).
    const double local_cell = cell_length_along(p, k1.d);
    const double h_max = params_.max_step > 0 ? params_.max_step : 4.0 * local_cell * scale;
    const double h_min = params_.min_step > 0 ? params_.min_step : 1e-12 * diagonal_ * scale;
    const double clip_below = 0.05 * local_cell * scale;  // near the boundary or a hole, shrink to this then stop
    const double spacing = params_.output_spacing > 0 ? params_.output_spacing : local_cell;
    RightHandSide f = [this](Point3 y) { return rhs(y); };
    bool rejected = false;
    h_ = std::min(h_, h_max);
    // Trilinear fields are smooth inside a cell but only continuous across its
    // faces, where a fifth-order error estimate is meaningless. Ending steps just
    // past the next face keeps every step inside one smooth piece; the controller's
    // own step h_ is kept, so a short step to a nearby face does not shrink it.
    double to_face = 1e300;
    Bounds3 cell;
    const bool face_stops = box_cells_ && params_.stop_at_cell_faces;
    if (face_stops) {
      cell = field_.cell_at(p, normalize(k1.d));
      to_face = distance_to_exit(p, k1.d) * scale * (1 + 1e-9) + 1e-12 * cell_ * scale;
    }
    for (int attempt = 0; attempt < 200; ++attempt) {
      if (h_ < h_min) return Termination::step_underflow;
      h_ = capped_step(path, h_);
      const double h_try = std::min(h_, to_face);
      const bool capped = h_try < h_;
      Dopri5Attempt a = dopri5_attempt(f, p, k1, h_try, params_.rtol, params_.atol);
      // The straight-line face distance is a guess: a curve bending towards another
      // face leaves the cell earlier. Then find where (on the dense output) and
      // take the step to there instead.
      if (face_stops && a.status == SampleStatus::ok) {
        const double leave_at = first_exit(a, cell);
        if (leave_at < 0.999) {
          to_face = std::max(leave_at * h_try * (1 + 1e-9), 1e-12 * cell_ * scale);
          ++stats_.rejected_steps;
          continue;
        }
      }
      if (a.status != SampleStatus::ok) {
        // Approach the boundary (or a NaN hole) by shrinking the step, then stop.
        if (h_try > clip_below) {
          h_ = h_try * 0.25;
          ++stats_.rejected_steps;
          rejected = true;
          continue;
        }
        if (a.status == SampleStatus::invalid) return Termination::invalid_value;
        return leave(path, k1, h_try * length(k1.d));
      }
      if (a.error > 1.0) {
        h_ = dopri5_next_step(h_try, a.error, true);
        ++stats_.rejected_steps;
        rejected = true;
        continue;
      }
      ++stats_.steps;
      const bool stiff = stiffness_.accepted(a.h_lambda);
      // Dense output so no output segment is longer than `spacing`.
      const double chord = distance(p, a.y1);
      const int pieces = std::clamp(int(std::ceil(chord / spacing)), 1, 64);
      for (int m = 1; m <= pieces; ++m) {
        const double theta = double(m) / pieces;
        const Point3 q = m == pieces ? a.y1 : dopri5_dense(a, theta);
        const double speed = k1.speed + (a.k7.speed - k1.speed) * theta;
        auto end = add_point(path, q, speed, h_try / pieces);
        if (end) return end;
      }
      const double next = dopri5_next_step(h_try, a.error, rejected);
      h_ = std::min(capped ? std::max(h_, next) : next, h_max);
      k1 = a.k7;
      if (stiff) return Termination::stiff;
      return std::nullopt;
    }
    return Termination::step_underflow;  // 200 rejections in a row: the step cannot be controlled
  }

  const FieldT& field_;
  const TraceParams& params_;
  const double sign_;
  // Counted here and added to total_ at the end: tracers in lockstep would
  // otherwise wait on each other's increments of one shared counter.
  TraceStats stats_;
  TraceStats& total_;
  const StopPredicate& too_close_;
  LoopDetector& loops_;
  double diagonal_ = 1, cell_ = 1, h_ = 0;
  Derivative k1_;  // the field at the path's last point
  long long steps_taken_ = 0;
  int disagreeing_steps_ = 0;
  bool box_cells_ = false, box_domain_ = false;
  double expected_segment_length_ = 0;
  StiffnessDetector stiffness_;
};

// Appends the curve traced from seed, its forward and backward parts as traced
// (either may be unused), to `out`.
void append_curve(Point3 seed, const Path& forward, const Path& backward, bool go_forward, bool go_backward,
                  CurveSet& out) {
  // Backward part reversed (negative arc length and time), then the forward part;
  // the seed appears once.
  const std::size_t nb = backward.points.size(), nf = forward.points.size();
  const std::size_t from_backward = nf > 0 && nb > 0 ? nb - 1 : nb;  // the seed once
  const std::size_t base = out.positions.size();
  const std::size_t total = base + from_backward + nf;
  out.positions.resize(total), out.arc_length.resize(total), out.speed.resize(total), out.time.resize(total);
  for (std::size_t r = 0; r < from_backward; ++r) {
    const std::size_t i = nb - 1 - r, o = base + r;
    out.positions[o] = backward.points[i];
    out.arc_length[o] = -backward.arc[i];
    out.speed[o] = backward.speed[i];
    out.time[o] = -backward.time[i];
  }
  const std::size_t fb = base + from_backward;
  std::copy(forward.points.begin(), forward.points.end(), out.positions.begin() + std::ptrdiff_t(fb));
  std::copy(forward.arc.begin(), forward.arc.end(), out.arc_length.begin() + std::ptrdiff_t(fb));
  std::copy(forward.speed.begin(), forward.speed.end(), out.speed.begin() + std::ptrdiff_t(fb));
  std::copy(forward.time.begin(), forward.time.end(), out.time.begin() + std::ptrdiff_t(fb));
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
}


// Traces seeds[i] for every i into `out`, in that order, with RK4 on a uniform
// grid, up to Lanes curves at a time on this thread: each RK4 stage is taken for
// every curve in flight before the next stage. A lone curve's stages form one
// chain of dependent samples and divisions, and its thread waits on their
// latency; the other curves' stages fill that wait. Each curve's arithmetic is
// the same as when it is traced alone (DirectionTracer::run), and so are its bits.
class LockstepTracer {
 public:
  static constexpr int lanes = 8;

  LockstepTracer(const UniformGrid& grid, const TraceParams& params) : grid_(grid), params_(params) {}

  TraceStats trace(const std::vector<Point3>& seeds, CurveSet& out) {
    TraceStats stats;
    const bool go_forward = params_.direction != TraceDirection::backward;
    const bool go_backward = params_.direction != TraceDirection::forward;
    const std::size_t n = seeds.size();
    if (forward_.size() < n) forward_.resize(n), backward_.resize(n);
    for (std::size_t i = 0; i < n; ++i) forward_[i].clear(), backward_[i].clear();
    // A job is a seed's index times 2, plus 1 for its backward part. A backward
    // part waits for its forward part: a closed orbit needs none.
    jobs_.clear();
    for (std::size_t i = 0; i < n; ++i) jobs_.push_back(std::uint32_t(2 * i + (go_forward ? 0 : 1)));
    std::size_t next_job = 0;
    auto path_of = [&](std::uint32_t job) -> Path& { return (job & 1 ? backward_ : forward_)[job >> 1]; };
    auto ended = [&](std::uint32_t job) {
      if (!(job & 1) && go_backward && forward_[job >> 1].end != Termination::closed_loop) jobs_.push_back(job | 1);
    };
    // Starts the next job that does not end at its seed; false when none is left.
    auto refill = [&](Lane& lane) {
      while (next_job < jobs_.size()) {
        const std::uint32_t job = jobs_[next_job++];
        lane.tracer.emplace(grid_, params_, job & 1 ? -1.0 : 1.0, stats, no_stop_, lane.loops);
        lane.job = job;
        if (lane.tracer->start(seeds[job >> 1], path_of(job))) return true;
        ended(job);
      }
      lane.tracer.reset();
      return false;
    };

    Lane* flight[lanes];
    for (;;) {
      int in_flight = 0;
      for (Lane& lane : lanes_) {
        if (!lane.tracer && !refill(lane)) continue;
        while (lane.tracer->stop_at_limit(path_of(lane.job))) {
          ended(lane.job);
          if (!refill(lane)) break;
        }
        if (!lane.tracer) continue;
        lane.tracer->begin_rk4(path_of(lane.job), lane.step);
        flight[in_flight++] = &lane;
      }
      if (in_flight == 0) break;
      // Stage by stage: one loop each, so that each loop's stage is a constant.
      for (int i = 0; i < in_flight; ++i) flight[i]->tracer->rk4_stage(0, flight[i]->step);
      for (int i = 0; i < in_flight; ++i) flight[i]->tracer->rk4_stage(1, flight[i]->step);
      for (int i = 0; i < in_flight; ++i) flight[i]->tracer->rk4_stage(2, flight[i]->step);
      for (int i = 0; i < in_flight; ++i) flight[i]->tracer->rk4_stage(3, flight[i]->step);
      for (int i = 0; i < in_flight; ++i) {
        Lane& lane = *flight[i];
        if (lane.tracer->end_rk4(path_of(lane.job), lane.step)) ended(lane.job), lane.tracer.reset();
      }
    }
    // Sized once: growing curve by curve would copy the chunk's points again.
    std::size_t points = 0;
    for (std::size_t i = 0; i < n; ++i) points += forward_[i].points.size() + backward_[i].points.size();
    out.reserve_points(out.points() + points);
    out.offsets.reserve(out.offsets.size() + n), out.seeds.reserve(out.seeds.size() + n);
    out.termination.reserve(out.termination.size() + n), out.termination_start.reserve(out.termination_start.size() + n);
    for (std::size_t i = 0; i < n; ++i) append_curve(seeds[i], forward_[i], backward_[i], go_forward, go_backward, out);
    return stats;
  }

 private:
  using Tracer = DirectionTracer<UniformGrid>;
  struct Lane {
    std::optional<Tracer> tracer;  // empty: no curve in this lane
    std::uint32_t job = 0;
    Tracer::Rk4Step step;
    LoopDetector loops;
  };

  const UniformGrid& grid_;
  const TraceParams& params_;
  const StopPredicate no_stop_;
  Lane lanes_[lanes];
  std::vector<Path> forward_, backward_;  // per seed; they keep their capacity
  std::vector<std::uint32_t> jobs_;
};

}  // namespace

// What a StreamlineTracer reuses from curve to curve.
struct StreamlineTracer::Buffers {
  // One direction's path and loop table, on cache lines of their own: directions
  // traced on two threads write them at every step.
  struct alignas(128) Direction {
    Path path;
    LoopDetector loops;
  };
  Direction forward, backward;
  std::unique_ptr<HelperThread> helper;  // directions traced in parallel
};

static void check_trace_params(const TraceParams& params) {
  if (!(params.step > 0) && params.integrator != Integrator::dopri5 && params.integrator != Integrator::cellface)
    throw UsageError("streamline step must be positive");
  if (params.integrator == Integrator::dopri5 && !(params.rtol > 0 && params.atol >= 0))
    throw UsageError("dopri5 needs rtol > 0 and atol >= 0");
}

StreamlineTracer::StreamlineTracer(const Field& field, const TraceParams& params, Directions directions)
    : field_(field), params_(params), buffers_(std::make_unique<Buffers>()) {
  check_trace_params(params);
  if (directions == Directions::in_parallel && params.direction == TraceDirection::both && HelperThread::worthwhile()) {
    try {
      buffers_->helper = std::make_unique<HelperThread>();
    } catch (const std::system_error&) {
      // No thread to be had: one direction after the other, the same curves.
    }
  }
}

StreamlineTracer::~StreamlineTracer() = default;

TraceStats StreamlineTracer::trace(Point3 seed, CurveSet& out, const StopPredicate& too_close,
                                   const std::function<bool()>& meanwhile) {
  TraceStats stats;
  Path& forward = buffers_->forward.path;
  Path& backward = buffers_->backward.path;
  forward.clear(), backward.clear();
  const bool go_forward = params_.direction != TraceDirection::backward;
  const bool go_backward = params_.direction != TraceDirection::forward;
  auto run = [&](double sign, Path& path, LoopDetector& loops, TraceStats& counts) {
    if (const auto* grid = dynamic_cast<const UniformGrid*>(&field_))
      return DirectionTracer<UniformGrid>(*grid, params_, sign, counts, too_close, loops).run(seed, path);
    if (const auto* grid = dynamic_cast<const CurvilinearGrid*>(&field_)) {
      const CurvilinearCursor cursor(*grid);  // this curve's own cell walk
      return DirectionTracer<CurvilinearCursor>(cursor, params_, sign, counts, too_close, loops).run(seed, path);
    }
    DirectionTracer<Field>(field_, params_, sign, counts, too_close, loops).run(seed, path);
  };
  if (buffers_->helper) {
    // Each direction has its own path, loop table and counts, and reads only the
    // field and too_close, so the two threads give what one after the other gives.
    TraceStats backward_stats;
    buffers_->helper->run_pair([&] { run(+1.0, forward, buffers_->forward.loops, stats); },
                               [&] { run(-1.0, backward, buffers_->backward.loops, backward_stats); },
                               [&] { return meanwhile && meanwhile(); });
    // A closed orbit traced forward is complete: its backward part is dropped,
    // uncounted, as if never traced (below).
    if (forward.end == Termination::closed_loop) backward.clear();
    else stats += backward_stats;
  } else {
    if (go_forward) run(+1.0, forward, buffers_->forward.loops, stats);
    // A closed orbit traced forward is complete: tracing it backward would repeat it.
    if (go_backward && !(go_forward && forward.end == Termination::closed_loop))
      run(-1.0, backward, buffers_->forward.loops, stats);
  }

  append_curve(seed, forward, backward, go_forward, go_backward, out);
  return stats;
}

TraceStats trace_streamline(const Field& field, Point3 seed, const TraceParams& params, CurveSet& out,
                            const StopPredicate& too_close) {
  return StreamlineTracer(field, params).trace(seed, out, too_close);
}

namespace {

// Spreads the low 10 bits of v to every third bit (for a 30-bit Morton code).
std::uint32_t spread_bits(std::uint32_t v) {
  v &= 0x3ff;
  v = (v | (v << 16)) & 0x030000ff;
  v = (v | (v << 8)) & 0x0300f00f;
  v = (v | (v << 4)) & 0x030c30c3;
  v = (v | (v << 2)) & 0x09249249;
  return v;
}

// The seeds' indices along a Morton (Z-order) curve over `box`, ties by index. A
// thread tracing seeds in this order follows curves that start near the last
// ones, in grid cells its cache still holds: random seeds on the 256^3 tornado
// traced about 10 % faster (measured) than in their given order.
std::vector<std::uint32_t> spatial_order(const std::vector<Point3>& seeds, const Bounds3& box) {
  auto cell = [](double x, double lo, double hi) -> std::uint32_t {
    const double t = hi > lo ? (x - lo) / (hi - lo) : 0.0;
    if (!(t > 0)) return 0;  // below the box, or NaN
    return t < 1 ? std::uint32_t(t * 1024) : 1023;
  };
  std::vector<std::pair<std::uint32_t, std::uint32_t>> keyed(seeds.size());
  for (std::size_t i = 0; i < seeds.size(); ++i) {
    const Point3 q = seeds[i];
    const std::uint32_t key = spread_bits(cell(q.x, box.min.x, box.max.x)) << 2 |
                              spread_bits(cell(q.y, box.min.y, box.max.y)) << 1 |
                              spread_bits(cell(q.z, box.min.z, box.max.z));
    keyed[i] = {key, std::uint32_t(i)};
  }
  std::sort(keyed.begin(), keyed.end());
  std::vector<std::uint32_t> order(seeds.size());
  for (std::size_t i = 0; i < seeds.size(); ++i) order[i] = keyed[i].second;
  return order;
}

}  // namespace

CurveSet trace_streamlines(const Field& field, const std::vector<Point3>& seeds, const TraceParams& params,
                           TraceStats* stats, const ProgressCallback& progress) {
  // Seeds are traced in fixed chunks of the spatial order, each into its own
  // CurveSet with one tracer (whose buffers serve the whole chunk). Neither the
  // chunks nor the order depend on the thread count, and every curve is copied to
  // its seed's place, so the result does not either. Up to 32 seeds a chunk, and
  // at least 64 chunks when there are that many seeds, so that both cores stay busy.
  const std::size_t n = seeds.size();
  if (n >= std::size_t(UINT32_MAX)) throw UsageError("too many seeds (at most 4294967294)");
  check_trace_params(params);  // before any work
  const std::vector<std::uint32_t> order = spatial_order(seeds, field.bounds());
  const std::size_t chunk = std::clamp<std::size_t>(n / 64, 1, 32);
  const std::size_t chunks = (n + chunk - 1) / chunk;
  std::vector<CurveSet> parts(chunks);
  std::vector<TraceStats> part_stats(chunks);
  std::atomic<std::size_t> done{0};
  std::mutex progress_mutex;
  // RK4 on a uniform grid, the common case, traces a chunk's curves in lockstep.
  const auto* grid = dynamic_cast<const UniformGrid*>(&field);
  const bool use_lockstep = grid && params.integrator == Integrator::rk4;
  tbb::parallel_for(tbb::blocked_range<std::size_t>(0, chunks, 1), [&](const auto& range) {
    std::optional<LockstepTracer> lockstep;
    if (use_lockstep) lockstep.emplace(*grid, params);
    std::vector<Point3> chunk_seeds;
    for (std::size_t c = range.begin(); c != range.end(); ++c) {
      const std::size_t end = std::min(n, (c + 1) * chunk);
      if (lockstep) {
        chunk_seeds.clear();
        for (std::size_t i = c * chunk; i != end; ++i) chunk_seeds.push_back(seeds[order[i]]);
        part_stats[c] = lockstep->trace(chunk_seeds, parts[c]);
      } else {
        StreamlineTracer tracer(field, params);
        for (std::size_t i = c * chunk; i != end; ++i) part_stats[c] += tracer.trace(seeds[order[i]], parts[c]);
      }
      const std::size_t now = done += end - c * chunk;
      if (progress) {
        std::lock_guard lock(progress_mutex);
        progress("trace", double(now) / double(n));
      }
    }
  });

  // Curve order[i] is curve i % chunk of part i / chunk.
  CurveSet all;
  all.offsets.assign(n + 1, 0);
  all.seeds.resize(n), all.termination.resize(n), all.termination_start.resize(n);
  for (std::size_t i = 0; i < n; ++i) {
    const CurveSet& part = parts[i / chunk];
    const std::size_t local = i % chunk, c = order[i];
    all.offsets[c + 1] = std::uint32_t(part.end(local) - part.begin(local));
    all.seeds[c] = part.seeds[local];
    all.termination[c] = part.termination[local];
    all.termination_start[c] = part.termination_start[local];
  }
  std::size_t points = 0;
  for (std::size_t c = 0; c < n; ++c) {
    points += all.offsets[c + 1];
    if (points >= std::size_t(UINT32_MAX)) throw UsageError("the traced curves have more than 4294967294 points");
    all.offsets[c + 1] = std::uint32_t(points);
  }
  all.positions.resize(points), all.arc_length.resize(points), all.speed.resize(points), all.time.resize(points);
  // Each part is copied to its curves' places and then freed, in parallel.
  tbb::parallel_for(tbb::blocked_range<std::size_t>(0, chunks, 1), [&](const auto& range) {
    for (std::size_t p = range.begin(); p != range.end(); ++p) {
      CurveSet& part = parts[p];
      for (std::size_t local = 0; local < part.curves(); ++local) {
        const std::size_t from = part.begin(local), count = part.end(local) - from;
        const std::size_t to = all.offsets[order[p * chunk + local]];
        std::copy_n(part.positions.begin() + std::ptrdiff_t(from), count, all.positions.begin() + std::ptrdiff_t(to));
        std::copy_n(part.arc_length.begin() + std::ptrdiff_t(from), count, all.arc_length.begin() + std::ptrdiff_t(to));
        std::copy_n(part.speed.begin() + std::ptrdiff_t(from), count, all.speed.begin() + std::ptrdiff_t(to));
        std::copy_n(part.time.begin() + std::ptrdiff_t(from), count, all.time.begin() + std::ptrdiff_t(to));
      }
      part = CurveSet{};  // its memory back before other parts are copied
    }
  });
  TraceStats total;
  for (const TraceStats& s : part_stats) total += s;
  if (stats) *stats = total;
  return all;
}

}  // namespace flowscene

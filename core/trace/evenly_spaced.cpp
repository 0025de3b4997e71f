#include "trace/evenly_spaced.h"

#include "trace/seeding.h"
#include "trace/streamlines.h"
#include "util/errors.h"
#include "util/floor_int.h"
#include "util/large_page_allocator.h"

#include <cmath>
#include <array>
#include <cstdint>
#include <functional>
#include <vector>

namespace flowscene {

namespace {

// Points of accepted lines on a dense lattice of cells over the domain: each cell
// heads a list of its points (indices into one array), so a query visits only the
// cells its ball overlaps, with no hashing, and inserting is O(1). A line's points
// are stored one after another, in order along it.
class PointGrid {
 public:
  PointGrid(const Bounds3& box, double cell) : cell_(cell), origin_{box.min.x, box.min.y, box.min.z} {
    const Vec3 e = box.extent();
    n_ = {int(std::floor(e.x / cell)) + 1, int(std::floor(e.y / cell)) + 1, int(std::floor(e.z / cell)) + 1};
    head_.assign(std::size_t(n_[0]) * std::size_t(n_[1]) * std::size_t(n_[2]), -1);
  }

  void insert(Point3 p) {
    const std::size_t c = index(cell_of(p.x, 0), cell_of(p.y, 1), cell_of(p.z, 2));
    next_.push_back(head_[c]);
    points_.push_back(p);
    head_[c] = std::int32_t(points_.size() - 1);
  }

  // Room for n points: growing by doubling copied and faulted in about twice the
  // final arrays, a tenth of the placement's time (the 15,000 tornado lines).
  void reserve(std::size_t n) { next_.reserve(n), points_.reserve(n); }

  // Is any stored point closer than r to p?
  bool any_within(Point3 p, double r) const { return find_within(p, r) >= 0; }

  // The same answer, for seeds offset one way from successive stations of a line:
  // the accepted line that rejected the last such seed (at stored point `hint`)
  // usually rejects this one too, with a point a few places from the last along
  // it. Those neighbours lie side by side in memory and are tried first (on the
  // tornado's 15,000 lines this cut the 2.7 million seed checks from about 0.7 s
  // to 0.3 s). `hint` becomes the rejecting point, if any.
  bool any_within_near(Point3 p, double r, std::int32_t& hint) const {
    if (hint >= 0) {
      const double r2 = r * r;
      const std::int32_t lo = std::max(0, hint - 8), hi = std::min(std::int32_t(points_.size()), hint + 9);
      for (std::int32_t q = lo; q < hi; ++q) {
        const Vec3 d = points_[std::size_t(q)] - p;
        if (dot(d, d) < r2) return hint = q, true;
      }
    }
    const std::int32_t q = find_within(p, r);
    if (q >= 0) hint = q;
    return q >= 0;
  }

  // A stored point closer than r to p (its index), or -1. Cells are visited
  // nearest first (a rejected seed usually finds its neighbour in its own cell),
  // and cells wholly farther than r are skipped.
  std::int32_t find_within(Point3 p, double r) const {
    const double r2 = r * r;
    // Cells are visited when nearer than r plus a billionth of a cell: the gap
    // from the cells' edges may round differently from the division that put a
    // point in its cell, and a cell holding a point within r must never be
    // skipped. The answer is then exact whichever cell finds the point first (the
    // hints of seed checks, which vary with the thread count, only choose that).
    const double r_visit = r + 1e-9 * cell_, r2_visit = r_visit * r_visit;
    struct Axis {
      int cells[8];
      double gap2[8];
      int n = 0;
    } axes[3];
    const double x[3] = {p.x, p.y, p.z};
    for (int a = 0; a < 3; ++a) {
      // The cells nearer than r on this axis: from x's own outwards, while the gap
      // (growing away from x) stays below r. No division finds their range.
      Axis& ax = axes[a];
      auto add = [&](int c) {
        const double g2 = square(gap(x[a], c, a));
        if (!(ax.n < 8 && g2 < r2_visit)) return false;
        ax.cells[ax.n] = c, ax.gap2[ax.n++] = g2;
        return true;
      };
      const int mid = cell_of(x[a], a);
      add(mid);
      for (int c = mid - 1; c >= 0 && add(c); --c) {
      }
      for (int c = mid + 1; c < n_[std::size_t(a)] && add(c); ++c) {
      }
    }
    for (int kk = 0; kk < axes[2].n; ++kk)
      for (int jj = 0; jj < axes[1].n; ++jj) {
        const double gyz = axes[2].gap2[kk] + axes[1].gap2[jj];
        if (gyz >= r2_visit) continue;
        for (int ii = 0; ii < axes[0].n; ++ii) {
          if (gyz + axes[0].gap2[ii] >= r2_visit) continue;
          for (std::int32_t q = head_[index(axes[0].cells[ii], axes[1].cells[jj], axes[2].cells[kk])]; q >= 0;
               q = next_[std::size_t(q)]) {
            const Vec3 d = points_[std::size_t(q)] - p;
            if (dot(d, d) < r2) return q;
          }
        }
      }
    return -1;
  }

 private:
  static double square(double v) { return v * v; }
  // Distance along `axis` from coordinate x to cell c (0 inside it).
  double gap(double x, int c, int axis) const {
    const double edge_lo = origin_[axis] + c * cell_, edge_hi = edge_lo + cell_;
    return x < edge_lo ? edge_lo - x : (x > edge_hi ? x - edge_hi : 0.0);
  }
  int cell_of(double x, int axis) const {  // clamped: points on or just outside the boundary use its cells
    const int c = floor_int((x - origin_[axis]) / cell_);
    return c < 0 ? 0 : (c >= n_[std::size_t(axis)] ? n_[std::size_t(axis)] - 1 : c);
  }
  std::size_t index(int i, int j, int k) const {
    return std::size_t(i) + std::size_t(n_[0]) * (std::size_t(j) + std::size_t(n_[1]) * std::size_t(k));
  }
  double cell_;
  double origin_[3];  // the box's low corner
  std::array<int, 3> n_{};
  // Huge pages: the points of 15,000 lines fill about 100 MB, read all over.
  std::vector<std::int32_t, LargePageAllocator<std::int32_t>> head_, next_;
  std::vector<Point3, LargePageAllocator<Point3>> points_;
};

// Two unit vectors perpendicular to t (and to each other).
void perpendiculars(Vec3 t, Vec3& a, Vec3& b) {
  Vec3 helper = std::fabs(t.x) < 0.6 ? Vec3{1, 0, 0} : Vec3{0, 1, 0};
  a = normalize(cross(t, helper));
  b = cross(t, a);
}

}  // namespace

CurveSet trace_evenly_spaced(const Field& field, const TraceParams& params_in, const EvenlySpacedParams& placement,
                             TraceStats* stats_out, const ProgressCallback& progress) {
  if (!(placement.d_sep > 0)) throw UsageError("evenly spaced placement: d_sep must be positive");
  if (!(placement.d_test_ratio > 0 && placement.d_test_ratio <= 1))
    throw UsageError("evenly spaced placement: d_test ratio must be in (0, 1]");
  const Bounds3 box = field.bounds();
  const Vec3 e = box.extent();
  const double volume_cells = std::max(e.x, placement.d_sep) * std::max(e.y, placement.d_sep) *
                              std::max(e.z, placement.d_sep) / std::pow(placement.d_sep, 3);
  // The point lattice holds 4 bytes per d_sep cell.
  if (volume_cells > 1.3e8)
    throw UsageError("evenly spaced placement: d_sep is too small for this domain (> 1.3e8 cells of d_sep)");

  TraceParams params = params_in;
  params.direction = TraceDirection::both;
  const double d_sep = placement.d_sep, d_test = placement.d_test_ratio * d_sep;
  const double min_length = placement.min_length_ratio * d_sep;
  // d_sep cells: a growing line's d_test = d_sep / 2 ball overlaps 2 x 2 x 2 of them.
  PointGrid accepted(box, d_sep);
  // Evenly spaced lines d_sep apart have about volume / d_sep^2 of length in all
  // (8,200 for the tornado's 15,000 lines against 7,800 from this). Room for half
  // as much again is reserved: address space only, until points are written. A
  // fixed-step curve has a point every step, and at most 2 max_steps + 1 a line;
  // the lattice holds those and more every d_test / 2.
  const bool fixed_step = params.parametrization == Parametrization::arc_length && params.step > 0 &&
                          (params.integrator == Integrator::rk4 || params.integrator == Integrator::euler);
  double curve_points = 1.5 * volume_cells * d_sep / (fixed_step ? params.step : 0.5 * d_test);
  if (fixed_step) curve_points = std::min(curve_points, double(placement.max_lines) * (2.0 * params.max_steps + 1));
  const double lattice_points = curve_points * (1 + (fixed_step ? params.step / (0.5 * d_test) : 1.0));
  const auto capped = [](double n) { return std::size_t(std::min(n, 8e6)); };  // beyond: grown as needed
  accepted.reserve(capped(lattice_points));
  StopPredicate too_close = [&](Point3 p) { return accepted.any_within(p, d_test); };

  CurveSet out;
  out.reserve_points(capped(curve_points));
  TraceStats stats;
  // One candidate line at a time: its two directions are the work to share.
  StreamlineTracer tracer(field, params, StreamlineTracer::Directions::in_parallel);
  CurveSet one;  // the candidate line, its arrays reused from try to try
  // Traces a seed found clear and keeps its line if it is long enough; meanwhile()
  // as in StreamlineTracer::trace.
  auto trace_candidate = [&](Point3 seed, const std::function<bool()>& meanwhile) {
    one.clear();
    stats += tracer.trace(seed, one, too_close, meanwhile);
    if (one.points() < 2) return false;
    const double len = one.arc_length.back() - one.arc_length.front();
    if (len < min_length) return false;
    // Densify what the hash stores so gaps between stored points stay below d_test/2.
    for (std::size_t i = 0; i < one.points(); ++i) {
      accepted.insert(one.positions[i]);
      if (i + 1 < one.points()) {
        double seg = distance(one.positions[i], one.positions[i + 1]);
        int extra = int(std::ceil(seg / (0.5 * d_test))) - 1;
        for (int m = 1; m <= extra && extra < 1000; ++m)
          accepted.insert(one.positions[i] + (one.positions[i + 1] - one.positions[i]) * (double(m) / (extra + 1)));
      }
    }
    out.append_curve(one, 0);
    return true;
  };
  // Is the seed inside the domain and d_sep clear of every accepted line?
  auto seed_clear = [&](Point3 seed, std::int32_t& hint) {
    return box.contains(seed) && !accepted.any_within_near(seed, d_sep * 0.999, hint);
  };

  // The first line: from the centre, or the first lattice point that yields a line.
  std::int32_t first_hint = -1;
  auto try_first = [&](Point3 seed) { return seed_clear(seed, first_hint) && trace_candidate(seed, {}); };
  if (!try_first(box.center()))
    for (const Point3& p : seed_grid(box, 5, 5, 5))
      if (try_first(p)) break;

  // Each accepted line in turn (first in, first out) gives a station every d_sep
  // of arc length, and each station four seeds d_sep across the line (Jobard and
  // Lefer), tried in order: a stream of candidates that depends only on the lines
  // accepted before. Checks of seeds against the accepted lines are the serial
  // part; some run on this thread while the helper finishes a candidate's backward
  // part, for later seeds in the stream. A seed rejected then stays rejected (lines
  // are only added), and one found clear is checked again if a line was accepted
  // since, so every seed meets the same test against the same lines as one at a time.
  enum class Check : std::uint8_t { not_yet, clear, rejected };
  struct Candidate {
    Point3 seed;
    int side;                    // 0-3 across the line; 0 starts a station
    Check check;
    std::size_t lines_at_check;  // out.curves() when it was found clear
  };
  std::vector<Candidate> stream;
  std::size_t head = 0;              // stream[head] is the next to try
  std::size_t next_to_precheck = 0;  // no earlier candidate is left unchecked ahead of head
  std::size_t lines_listed = 0;      // accepted lines whose candidates are in the stream
  std::int32_t hints[4] = {-1, -1, -1, -1};  // per side: the point that rejected its last seed
  // Appends the next accepted line's candidates; false when every line is listed.
  auto list_next_line = [&] {
    if (lines_listed == out.curves()) return false;
    const std::size_t c = lines_listed++;
    double next_arc = out.arc_length[out.begin(c)];
    for (std::size_t i = out.begin(c); i + 1 < out.end(c); ++i) {
      if (out.arc_length[i] < next_arc) continue;
      next_arc = out.arc_length[i] + d_sep;
      Vec3 t = normalize(out.positions[i + 1] - out.positions[i]);
      if (length(t) == 0) continue;
      Vec3 a, b;
      perpendiculars(t, a, b);
      const Point3 p = out.positions[i];
      const Vec3 offsets[4] = {a, -a, b, -b};
      for (int o = 0; o < 4; ++o) stream.push_back({p + offsets[o] * d_sep, o, Check::not_yet, 0});
    }
    return true;
  };
  auto check = [&](Candidate& k) {
    k.check = seed_clear(k.seed, hints[k.side]) ? Check::clear : Check::rejected;
    k.lines_at_check = out.curves();
  };
  // Checks the next unchecked candidate ahead, up to 4096 ahead; false when none is left.
  const std::function<bool()> precheck_next = [&] {
    for (;;) {
      while (next_to_precheck < stream.size() && stream[next_to_precheck].check != Check::not_yet) ++next_to_precheck;
      if (next_to_precheck - head >= 4096) return false;
      if (next_to_precheck < stream.size()) break;
      if (!list_next_line()) return false;
    }
    check(stream[next_to_precheck++]);
    return true;
  };

  for (;;) {
    // Tried candidates are dropped now and then, so the stream stays short.
    if (head >= 4096 && 2 * head >= stream.size()) {
      stream.erase(stream.begin(), stream.begin() + std::ptrdiff_t(head));
      next_to_precheck -= head, head = 0;
    }
    if (head == stream.size() && !list_next_line()) break;
    if (head == stream.size()) continue;  // a line without stations
    Candidate& cand = stream[head++];
    next_to_precheck = std::max(next_to_precheck, head);
    // Stations start only below max_lines; a started station tries all four.
    if (cand.side == 0 && int(out.curves()) >= placement.max_lines) break;
    if (cand.check == Check::rejected) continue;
    if (cand.check == Check::not_yet || cand.lines_at_check != out.curves()) {
      check(cand);
      if (cand.check == Check::rejected) continue;
    }
    trace_candidate(cand.seed, precheck_next);
    if (progress) progress("placement", std::min(1.0, double(out.curves()) / placement.max_lines));
  }
  if (stats_out) *stats_out = stats;
  return out;
}

}  // namespace flowscene

#include "trace/evenly_spaced.h"

#include "trace/seeding.h"
#include "trace/streamlines.h"
#include "util/errors.h"

#include <cmath>
#include <deque>
#include <unordered_map>

namespace flowscene {

namespace {

// Points of accepted lines, hashed on a d_sep lattice.
class PointHash {
 public:
  explicit PointHash(double cell) : cell_(cell) {}

  void insert(Point3 p) { buckets_[key(cell_of(p))].push_back(p); }

  // Is any stored point closer than r (r <= cell) to p?
  bool any_within(Point3 p, double r) const {
    const auto c = cell_of(p);
    const double r2 = r * r;
    for (long dz = -1; dz <= 1; ++dz)
      for (long dy = -1; dy <= 1; ++dy)
        for (long dx = -1; dx <= 1; ++dx) {
          auto it = buckets_.find(key({c[0] + dx, c[1] + dy, c[2] + dz}));
          if (it == buckets_.end()) continue;
          for (const Point3& q : it->second) {
            Vec3 d = q - p;
            if (dot(d, d) < r2) return true;
          }
        }
    return false;
  }

 private:
  std::array<long, 3> cell_of(Point3 p) const {
    return {long(std::floor(p.x / cell_)), long(std::floor(p.y / cell_)), long(std::floor(p.z / cell_))};
  }
  static std::uint64_t key(std::array<long, 3> c) {
    return (std::uint64_t(c[0] & 0x1fffff) << 42) | (std::uint64_t(c[1] & 0x1fffff) << 21) |
           std::uint64_t(c[2] & 0x1fffff);
  }
  double cell_;
  std::unordered_map<std::uint64_t, std::vector<Point3>> buckets_;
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
  if (volume_cells > 1e9) throw UsageError("evenly spaced placement: d_sep is too small for this domain (> 1e9 cells)");

  TraceParams params = params_in;
  params.direction = TraceDirection::both;
  const double d_sep = placement.d_sep, d_test = placement.d_test_ratio * d_sep;
  const double min_length = placement.min_length_ratio * d_sep;
  PointHash accepted(d_sep);
  StopPredicate too_close = [&](Point3 p) { return accepted.any_within(p, d_test); };

  CurveSet out;
  TraceStats stats;
  std::deque<std::size_t> queue;  // accepted curves whose neighbours are still to be seeded
  auto try_seed = [&](Point3 seed) {
    if (!box.contains(seed) || accepted.any_within(seed, d_sep * 0.999)) return false;
    CurveSet one;
    stats += trace_streamline(field, seed, params, one, too_close);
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
    queue.push_back(out.curves() - 1);
    return true;
  };

  // The first line: from the centre, or the first lattice point that yields a line.
  if (!try_seed(box.center()))
    for (const Point3& p : seed_grid(box, 5, 5, 5))
      if (try_seed(p)) break;

  while (!queue.empty() && int(out.curves()) < placement.max_lines) {
    const std::size_t c = queue.front();
    queue.pop_front();
    double next_arc = out.arc_length[out.begin(c)];
    for (std::size_t i = out.begin(c); i + 1 < out.end(c) && int(out.curves()) < placement.max_lines; ++i) {
      if (out.arc_length[i] < next_arc) continue;
      next_arc = out.arc_length[i] + d_sep;
      Vec3 t = normalize(out.positions[i + 1] - out.positions[i]);
      if (length(t) == 0) continue;
      Vec3 a, b;
      perpendiculars(t, a, b);
      const Point3 p = out.positions[i];
      for (Vec3 offset : {a, -a, b, -b}) try_seed(p + offset * d_sep);
    }
    if (progress) progress("placement", std::min(1.0, double(out.curves()) / placement.max_lines));
  }
  if (stats_out) *stats_out = stats;
  return out;
}

}  // namespace flowscene

#include "field/curvilinear_grid.h"

#include "util/errors.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <limits>

namespace flowscene {

namespace {

// A parametric point this far outside [0, 1] still counts as inside, so points on
// shared faces are found in either cell despite rounding.
constexpr double inside_eps = 1e-9;
constexpr int newton_iterations = 24;
constexpr int walk_steps = 24;

// The trilinear map written as a polynomial in (r, s, t):
//   x = a0 + a1 r + a2 s + a3 t + a4 rs + a5 rt + a6 st + a7 rst,
// with corner c (bit 0: i+1, bit 1: j+1, bit 2: k+1).
struct TrilinearMap {
  Vec3 a0, a1, a2, a3, a4, a5, a6, a7;

  explicit TrilinearMap(const std::array<Point3, 8>& c) {
    const Point3 o{0, 0, 0};
    Vec3 v[8];
    for (int n = 0; n < 8; ++n) v[n] = c[std::size_t(n)] - o;
    a0 = v[0];
    a1 = v[1] - v[0];
    a2 = v[2] - v[0];
    a3 = v[4] - v[0];
    a4 = v[3] - v[1] - v[2] + v[0];
    a5 = v[5] - v[1] - v[4] + v[0];
    a6 = v[6] - v[2] - v[4] + v[0];
    a7 = v[7] - v[3] - v[5] - v[6] + v[1] + v[2] + v[4] - v[0];
  }
  Vec3 at(double r, double s, double t) const {
    return a0 + a1 * r + a2 * s + a3 * t + a4 * (r * s) + a5 * (r * t) + a6 * (s * t) + a7 * (r * s * t);
  }
  // Columns d x/d r, d x/d s, d x/d t.
  void jacobian(double r, double s, double t, Vec3& dr, Vec3& ds, Vec3& dt) const {
    dr = a1 + a4 * s + a5 * t + a7 * (s * t);
    ds = a2 + a4 * r + a6 * t + a7 * (r * t);
    dt = a3 + a5 * r + a6 * s + a7 * (r * s);
  }
};

bool inside_unit(double r, double s, double t) {
  return r >= -inside_eps && r <= 1 + inside_eps && s >= -inside_eps && s <= 1 + inside_eps && t >= -inside_eps &&
         t <= 1 + inside_eps;
}

void trilinear_weights(double r, double s, double t, double w[8]) {
  for (int n = 0; n < 8; ++n)
    w[n] = (n & 1 ? r : 1 - r) * (n & 2 ? s : 1 - s) * (n & 4 ? t : 1 - t);
}

Bounds3 empty_box() {
  const double inf = std::numeric_limits<double>::infinity();
  return {{inf, inf, inf}, {-inf, -inf, -inf}};
}
void grow(Bounds3& b, Point3 p) {
  b.min = {std::min(b.min.x, p.x), std::min(b.min.y, p.y), std::min(b.min.z, p.z)};
  b.max = {std::max(b.max.x, p.x), std::max(b.max.y, p.y), std::max(b.max.z, p.z)};
}
void grow(Bounds3& b, const Bounds3& o) {
  grow(b, o.min);
  grow(b, o.max);
}

std::string g4(double v) {
  char text[32];
  std::snprintf(text, sizeof text, "%.4g", v);
  return text;
}

}  // namespace

CurvilinearGrid::CurvilinearGrid(std::vector<CurvilinearBlock> blocks, std::vector<std::string> scalar_names,
                                 std::optional<Vec3> free_stream)
    : blocks_(std::move(blocks)), scalar_names_(std::move(scalar_names)), free_stream_(free_stream) {
  if (blocks_.empty()) throw UsageError("a curvilinear grid needs at least one block");
  bounds_ = empty_box();
  min_edge_ = std::numeric_limits<double>::infinity();
  max_edge_ = 0;
  for (std::size_t b = 0; b < blocks_.size(); ++b) {
    const CurvilinearBlock& B = blocks_[b];
    const std::string name = "curvilinear block " + std::to_string(b + 1);
    if (B.dims.nx < 2 || B.dims.ny < 2 || B.dims.nz < 2)
      throw UsageError(name + ": needs at least 2 nodes along i, j and k");
    const std::size_t n = B.dims.count();
    if (B.xyz.size() != 3 * n || B.vectors.size() != 3 * n) throw UsageError(name + ": arrays do not match its dimensions");
    if (!B.iblank.empty() && B.iblank.size() != n) throw UsageError(name + ": iblank does not match its dimensions");
    if (B.scalars.size() != scalar_names_.size()) throw UsageError(name + ": scalar arrays do not match their names");
    for (const auto& a : B.scalars)
      if (a.size() != n) throw UsageError(name + ": a scalar array does not match its dimensions");
    for (std::size_t m = 0; m < n; ++m) {
      const Point3 p = B.node(m);
      if (!std::isfinite(p.x) || !std::isfinite(p.y) || !std::isfinite(p.z))
        throw UsageError(name + ": node " + std::to_string(m) + " has a non-finite coordinate");
      grow(bounds_, p);
    }
    // Edge lengths along each index direction; collapsed edges (a grid's axis or
    // apex) have length 0 and are left out.
    const int d[3] = {B.dims.nx, B.dims.ny, B.dims.nz};
    for (int k = 0; k < d[2]; ++k)
      for (int j = 0; j < d[1]; ++j)
        for (int i = 0; i < d[0]; ++i) {
          const int idx[3] = {i, j, k};
          for (int a = 0; a < 3; ++a) {
            if (idx[a] + 1 >= d[a]) continue;
            const std::size_t m0 = B.index(i, j, k);
            const std::size_t m1 = B.index(i + (a == 0), j + (a == 1), k + (a == 2));
            const double e = distance(B.node(m0), B.node(m1));
            if (e > 0) min_edge_ = std::min(min_edge_, e), max_edge_ = std::max(max_edge_, e);
          }
        }
  }
  if (!(max_edge_ > 0)) throw UsageError("curvilinear grid: every cell is collapsed to a point");

  classes_.resize(blocks_.size());
  for (std::size_t b = 0; b < blocks_.size(); ++b) {
    const CurvilinearBlock& B = blocks_[b];
    auto& cls = classes_[b];
    cls.assign(std::size_t(B.dims.nx - 1) * std::size_t(B.dims.ny - 1) * std::size_t(B.dims.nz - 1), 2);
    if (B.iblank.empty()) continue;
    for (int k = 0; k + 1 < B.dims.nz; ++k)
      for (int j = 0; j + 1 < B.dims.ny; ++j)
        for (int i = 0; i + 1 < B.dims.nx; ++i) {
          std::uint8_t c = 2;
          for (int n = 0; n < 8; ++n) {
            const int v = B.iblank[B.index(i + (n & 1), j + ((n >> 1) & 1), k + ((n >> 2) & 1))];
            if (v == 0) c = 0;
            else if (v < 0 && c == 2) c = 1;
          }
          cls[std::size_t(i) + std::size_t(B.dims.nx - 1) * (std::size_t(j) + std::size_t(B.dims.ny - 1) * std::size_t(k))] = c;
        }
  }
  build_hierarchy();
}

std::size_t CurvilinearGrid::cell_count() const {
  std::size_t n = 0;
  for (const auto& B : blocks_) n += std::size_t(B.dims.nx - 1) * std::size_t(B.dims.ny - 1) * std::size_t(B.dims.nz - 1);
  return n;
}

std::array<Point3, 8> CurvilinearGrid::corners(int block, int i, int j, int k) const {
  const CurvilinearBlock& B = blocks_[std::size_t(block)];
  std::array<Point3, 8> c;
  for (int n = 0; n < 8; ++n) c[std::size_t(n)] = B.node(B.index(i + (n & 1), j + ((n >> 1) & 1), k + ((n >> 2) & 1)));
  return c;
}

std::uint8_t CurvilinearGrid::cell_class(int block, int i, int j, int k) const {
  const GridDims d = blocks_[std::size_t(block)].dims;
  return classes_[std::size_t(block)]
                 [std::size_t(i) + std::size_t(d.nx - 1) * (std::size_t(j) + std::size_t(d.ny - 1) * std::size_t(k))];
}

Point3 CurvilinearGrid::position(int block, int i, int j, int k, double r, double s, double t) const {
  const Vec3 x = TrilinearMap(corners(block, i, j, k)).at(r, s, t);
  return {x.x, x.y, x.z};
}

// Newton's method on F(r) = x(r) - p from the cell centre. Each step solves
// J d = -F by Cramer's rule and backtracks (halving) until |F| decreases, so a
// strongly warped cell cannot throw the iterate far away; the iterate is also kept
// within [-1, 2]^3, enough to tell a walk which neighbour to try.
bool CurvilinearGrid::cell_coordinates(int block, int i, int j, int k, Point3 p, double& r, double& s, double& t,
                                       bool from_guess) const {
  const TrilinearMap m(corners(block, i, j, k));
  const Vec3 target = p - Point3{0, 0, 0};
  const double scale = length(m.a1) + length(m.a2) + length(m.a3);
  if (from_guess) r = std::clamp(r, -1.0, 2.0), s = std::clamp(s, -1.0, 2.0), t = std::clamp(t, -1.0, 2.0);
  else r = s = t = 0.5;
  Vec3 F = m.at(r, s, t) - target;
  double f = length(F);
  const double tol = 1e-13 * (scale + std::fabs(target.x) + std::fabs(target.y) + std::fabs(target.z));
  for (int it = 0; it < newton_iterations && f > tol; ++it) {
    Vec3 jr, js, jt;
    m.jacobian(r, s, t, jr, js, jt);
    const double det = dot(jr, cross(js, jt));
    if (!(std::fabs(det) > 1e-14 * scale * scale * scale)) return false;  // collapsed here
    // Cramer's rule for [jr js jt] d = -F.
    const Vec3 b = -F;
    const double dr = dot(b, cross(js, jt)) / det, ds = dot(jr, cross(b, jt)) / det, dt = dot(jr, cross(js, b)) / det;
    double lambda = 1;
    bool improved = false;
    for (int half = 0; half < 12; ++half, lambda *= 0.5) {
      const double rn = std::clamp(r + lambda * dr, -1.0, 2.0), sn = std::clamp(s + lambda * ds, -1.0, 2.0),
                   tn = std::clamp(t + lambda * dt, -1.0, 2.0);
      const Vec3 Fn = m.at(rn, sn, tn) - target;
      const double fn = length(Fn);
      if (fn < f) {
        const double moved = std::max({std::fabs(rn - r), std::fabs(sn - s), std::fabs(tn - t)});
        r = rn, s = sn, t = tn, F = Fn, f = fn;
        improved = moved > 1e-12;  // quadratic convergence: the next step would be ~1e-24
        break;
      }
    }
    if (!improved) break;  // converged, or as close as rounding allows
  }
  return f <= 1e-7 * scale && inside_unit(r, s, t);
}

bool CurvilinearGrid::locate(Point3 p, CellLocation& hint) const {
  if (hint.block >= 0) {
    CellLocation c = hint;
    const GridDims d = blocks_[std::size_t(c.block)].dims;
    // Newton starts from the previous answer: along a curve the next point is close,
    // so one or two iterations suffice.
    double r = c.r, s = c.s, t = c.t;
    for (int step = 0; step < walk_steps; ++step) {
      const bool inside = cell_coordinates(c.block, c.i, c.j, c.k, p, r, s, t, true);
      if (inside) {
        if (cell_class(c.block, c.i, c.j, c.k) != 2) break;  // a hole or fringe: let the search decide
        c.r = r, c.s = s, c.t = t;
        hint = c;
        return true;
      }
      // Walk one cell along the parametric coordinate that is furthest outside.
      const double over[3] = {std::max(-r, r - 1), std::max(-s, s - 1), std::max(-t, t - 1)};
      const int axis = over[0] >= over[1] && over[0] >= over[2] ? 0 : (over[1] >= over[2] ? 1 : 2);
      const double u = axis == 0 ? r : (axis == 1 ? s : t);
      if (!(over[axis] > inside_eps)) break;  // Newton failed inside the cell (collapsed)
      int* idx[3] = {&c.i, &c.j, &c.k};
      const int limit[3] = {d.nx - 2, d.ny - 2, d.nz - 2};
      const int next = *idx[axis] + (u > 1 ? 1 : -1);
      if (next < 0 || next > limit[axis]) break;  // off the block: maybe another block
      *idx[axis] = next;
      double* coord[3] = {&r, &s, &t};
      *coord[axis] += u > 1 ? -1.0 : 1.0;  // the same point in the neighbour's coordinates, roughly
    }
  }
  hint.block = -1;
  return search(p, hint);
}

bool CurvilinearGrid::search(Point3 p, CellLocation& out) const {
  if (!bounds_.contains(p) || nodes_.empty()) return false;
  std::uint32_t stack[64];
  int top = 0;
  stack[top++] = 0;
  bool have_fringe = false;
  CellLocation fringe;
  while (top > 0) {
    const Node& n = nodes_[stack[--top]];
    if (!n.box.contains(p)) continue;
    if (n.count == 0) {
      // Right child pushed first, so the left one is visited first: a fixed order.
      stack[top++] = n.first + 1;
      stack[top++] = n.first;
      continue;
    }
    for (std::uint32_t c = n.first; c < n.first + n.count; ++c) {
      if (!cell_boxes_[c].contains(p)) continue;
      const CellRef& ref = cells_[c];
      const int b = int(ref.block), i = int(ref.i), j = int(ref.j), k = int(ref.k);
      const std::uint8_t cls = cell_class(b, i, j, k);
      if (cls == 0 || (cls == 1 && have_fringe)) continue;
      double r, s, t;
      if (!cell_coordinates(b, i, j, k, p, r, s, t)) continue;
      const CellLocation loc{b, i, j, k, r, s, t};
      if (cls == 2) {
        out = loc;
        return true;
      }
      fringe = loc, have_fringe = true;
    }
  }
  if (have_fringe) out = fringe;
  return have_fringe;
}

// A median-split hierarchy over the cells' boxes, leaves of up to 4 cells. Boxes
// are padded by the inside tolerance so a point on a face finds both cells.
void CurvilinearGrid::build_hierarchy() {
  std::vector<CellRef> refs;
  std::vector<Bounds3> boxes;
  std::vector<Point3> centres;
  refs.reserve(cell_count());
  for (std::size_t b = 0; b < blocks_.size(); ++b) {
    const GridDims d = blocks_[b].dims;
    for (int k = 0; k + 1 < d.nz; ++k)
      for (int j = 0; j + 1 < d.ny; ++j)
        for (int i = 0; i + 1 < d.nx; ++i) {
          if (cell_class(int(b), i, j, k) == 0) continue;
          Bounds3 box = empty_box();
          for (const Point3& c : corners(int(b), i, j, k)) grow(box, c);
          const Vec3 pad = box.extent() * 1e-8 + Vec3{1, 1, 1} * (1e-12 * max_edge_);
          box.min = box.min - pad, box.max = box.max + pad;
          refs.push_back({std::uint32_t(b), std::uint32_t(i), std::uint32_t(j), std::uint32_t(k)});
          boxes.push_back(box);
          centres.push_back(box.center());
        }
  }
  std::vector<std::uint32_t> order(refs.size());
  for (std::size_t n = 0; n < order.size(); ++n) order[n] = std::uint32_t(n);
  nodes_.clear();
  if (order.empty()) return;
  nodes_.reserve(2 * order.size() / 2 + 2);
  struct Task {
    std::uint32_t node, lo, hi;
  };
  std::vector<Task> tasks;
  nodes_.push_back({});
  tasks.push_back({0, 0, std::uint32_t(order.size())});
  while (!tasks.empty()) {
    const Task task = tasks.back();
    tasks.pop_back();
    Bounds3 box = empty_box(), cbox = empty_box();
    for (std::uint32_t n = task.lo; n < task.hi; ++n) grow(box, boxes[order[n]]), grow(cbox, centres[order[n]]);
    nodes_[task.node].box = box;
    if (task.hi - task.lo <= 4) {
      nodes_[task.node].first = task.lo, nodes_[task.node].count = task.hi - task.lo;
      continue;
    }
    const Vec3 e = cbox.extent();
    const int axis = e.x >= e.y && e.x >= e.z ? 0 : (e.y >= e.z ? 1 : 2);
    const std::uint32_t mid = task.lo + (task.hi - task.lo) / 2;
    // Ties broken by cell number, so the split does not depend on the library's
    // selection algorithm.
    std::nth_element(order.begin() + task.lo, order.begin() + mid, order.begin() + task.hi,
                     [&](std::uint32_t a, std::uint32_t b) {
                       const double ca = centres[a][axis], cb = centres[b][axis];
                       return ca < cb || (ca == cb && a < b);
                     });
    const auto left = std::uint32_t(nodes_.size());
    nodes_.push_back({});
    nodes_.push_back({});
    nodes_[task.node].first = left, nodes_[task.node].count = 0;
    tasks.push_back({left + 1, mid, task.hi});
    tasks.push_back({left, task.lo, mid});
  }
  cells_.resize(order.size());
  cell_boxes_.resize(order.size());
  for (std::size_t n = 0; n < order.size(); ++n) cells_[n] = refs[order[n]], cell_boxes_[n] = boxes[order[n]];
}

Sample CurvilinearGrid::vector_at(const CellLocation& loc) const {
  const CurvilinearBlock& B = blocks_[std::size_t(loc.block)];
  double w[8];
  trilinear_weights(loc.r, loc.s, loc.t, w);
  double v[3] = {0, 0, 0};
  for (int n = 0; n < 8; ++n) {
    const std::size_t m = 3 * B.index(loc.i + (n & 1), loc.j + ((n >> 1) & 1), loc.k + ((n >> 2) & 1));
    for (int a = 0; a < 3; ++a) v[a] += w[n] * double(B.vectors[m + std::size_t(a)]);
  }
  const Vec3 out{v[0], v[1], v[2]};
  if (!is_finite(out)) return {{}, SampleStatus::invalid};
  return {out, SampleStatus::ok};
}

double CurvilinearGrid::scalar_at(int index, const CellLocation& loc) const {
  const CurvilinearBlock& B = blocks_[std::size_t(loc.block)];
  const std::vector<float>& a = B.scalars[std::size_t(index)];
  double w[8], v = 0;
  trilinear_weights(loc.r, loc.s, loc.t, w);
  for (int n = 0; n < 8; ++n) v += w[n] * double(a[B.index(loc.i + (n & 1), loc.j + ((n >> 1) & 1), loc.k + ((n >> 2) & 1))]);
  return v;
}

Sample CurvilinearGrid::sample(Point3 p) const {
  CellLocation loc;
  if (!search(p, loc)) return {{}, SampleStatus::outside};
  return vector_at(loc);
}

std::optional<double> CurvilinearGrid::sample_scalar(int index, Point3 p) const {
  if (index < 0 || std::size_t(index) >= scalar_names_.size()) return std::nullopt;
  CellLocation loc;
  if (!search(p, loc)) return std::nullopt;
  const double v = scalar_at(index, loc);
  if (!std::isfinite(v)) return std::nullopt;
  return v;
}

double CurvilinearGrid::cell_size(const CellLocation& loc) const {
  if (loc.block < 0) return min_edge_;
  const auto c = corners(loc.block, loc.i, loc.j, loc.k);
  double shortest = std::numeric_limits<double>::infinity();
  for (int n = 0; n < 8; ++n)
    for (int a = 0; a < 3; ++a) {
      const int m = n | (1 << a);
      if (m == n) continue;
      const double e = distance(c[std::size_t(n)], c[std::size_t(m)]);
      if (e > 0) shortest = std::min(shortest, e);
    }
  return std::isfinite(shortest) ? shortest : min_edge_;
}

Bounds3 CurvilinearGrid::cell_box(const CellLocation& loc, Point3 p) const {
  if (loc.block < 0) {
    const Vec3 h{min_edge_, min_edge_, min_edge_};
    return {p - h * 0.5, p + h * 0.5};
  }
  Bounds3 box = empty_box();
  for (const Point3& c : corners(loc.block, loc.i, loc.j, loc.k)) grow(box, c);
  return box;
}

double CurvilinearGrid::cell_size(Point3 p) const {
  CellLocation loc;
  search(p, loc);
  return cell_size(loc);
}

Bounds3 CurvilinearGrid::cell_at(Point3 p, Vec3 /*dir*/) const {
  CellLocation loc;
  search(p, loc);
  return cell_box(loc, p);
}

namespace {

// Where the ray o + t d crosses the bilinear patch
//   x(u, v) = (1-u)(1-v) q00 + u(1-v) q10 + (1-u)v q01 + uv q11,   u, v in [0, 1].
// Projected onto two directions perpendicular to d the two coordinates of
// x(u, v) - o must vanish: two bilinear equations in (u, v); eliminating u leaves a
// quadratic in v (as in Ramsey, Potter & Hansen 2004, "Ray bilinear patch
// intersections"). Writes up to 2 ray parameters into t; returns the count.
int hit_bilinear(Point3 o, Vec3 d, Point3 q00, Point3 q10, Point3 q01, Point3 q11, double t[2]) {
  Vec3 e1, e2;
  frame_around(normalize(d), e1, e2);
  auto proj = [&](Point3 q) { return std::array<double, 2>{dot(q - o, e1), dot(q - o, e2)}; };
  const auto a = proj(q00), p10 = proj(q10), p01 = proj(q01), p11 = proj(q11);
  double b[2], c[2], e[2];
  for (int m = 0; m < 2; ++m) b[m] = p10[m] - a[m], c[m] = p01[m] - a[m], e[m] = p11[m] - p10[m] - p01[m] + a[m];
  // (a1 + v c1)(b0 + v e0) - (b1 + v e1)(a0 + v c0) = 0
  const double A = c[1] * e[0] - e[1] * c[0];
  const double B = a[1] * e[0] + c[1] * b[0] - b[1] * c[0] - e[1] * a[0];
  const double C = a[1] * b[0] - b[1] * a[0];
  double roots[2];
  int nroots = 0;
  const double size = std::fabs(A) + std::fabs(B) + std::fabs(C);
  if (!(size > 0)) return 0;
  if (std::fabs(A) <= 1e-12 * size) {
    if (std::fabs(B) > 1e-300) roots[nroots++] = -C / B;
  } else {
    const double disc = B * B - 4 * A * C;
    if (disc < -1e-12 * B * B) return 0;
    const double sq = std::sqrt(std::max(disc, 0.0));
    const double qv = -0.5 * (B + (B >= 0 ? sq : -sq));  // the stable pair of roots
    roots[nroots++] = qv / A;
    if (std::fabs(qv) > 1e-300) roots[nroots++] = C / qv;
  }
  constexpr double tol = 1e-9;
  int count = 0;
  for (int r = 0; r < nroots; ++r) {
    const double v = roots[r];
    if (!(v >= -tol && v <= 1 + tol)) continue;
    // u from whichever equation is better conditioned.
    const double d0 = b[0] + v * e[0], d1 = b[1] + v * e[1];
    const double u = std::fabs(d0) >= std::fabs(d1) ? -(a[0] + v * c[0]) / d0 : -(a[1] + v * c[1]) / d1;
    if (!(u >= -tol && u <= 1 + tol)) continue;
    const Vec3 x = (q00 - o) * ((1 - u) * (1 - v)) + (q10 - o) * (u * (1 - v)) + (q01 - o) * ((1 - u) * v) +
                   (q11 - o) * (u * v);
    t[count++] = dot(x, d) / dot(d, d);
  }
  return count;
}

}  // namespace

int CurvilinearGrid::face_hits(int block, int i, int j, int k, int face, Point3 o, Vec3 d, double t[2]) const {
  const auto c = corners(block, i, j, k);
  // Cyclic corners q0 q1 q2 q3 are the patch's (0,0), (1,0), (1,1), (0,1).
  const int* q = face_corners[face];
  return hit_bilinear(o, d, c[std::size_t(q[0])], c[std::size_t(q[1])], c[std::size_t(q[3])], c[std::size_t(q[2])], t);
}

double CurvilinearGrid::cell_exit(int block, int i, int j, int k, Point3 o, Vec3 d, double t_min, int skip_face,
                                  int& exit_face) const {
  double best = std::numeric_limits<double>::infinity();
  exit_face = -1;
  for (int f = 0; f < 6; ++f) {
    if (f == skip_face) continue;
    double t[2];
    const int n = face_hits(block, i, j, k, f, o, d, t);
    for (int m = 0; m < n; ++m)
      if (t[m] > t_min && t[m] < best) best = t[m], exit_face = f;
  }
  return best;
}

double CurvilinearGrid::distance_to_face(CellLocation& loc, Point3 p, Vec3 u) const {
  const auto c = corners(loc.block, loc.i, loc.j, loc.k);
  const double eps = 1e-9 * distance(c[0], c[7]);
  int face = -1;
  const double ahead = cell_exit(loc.block, loc.i, loc.j, loc.k, p, u, eps, -1, face);
  if (ahead < std::numeric_limits<double>::infinity()) return ahead;
  // p sits on the face it leaves by: the one crossed within +-eps.
  cell_exit(loc.block, loc.i, loc.j, loc.k, p, u, -eps, -1, face);
  if (face < 0) return std::numeric_limits<double>::infinity();
  const GridDims d = blocks_[std::size_t(loc.block)].dims;
  int idx[3] = {loc.i, loc.j, loc.k};
  const int limit[3] = {d.nx - 2, d.ny - 2, d.nz - 2}, axis = face / 2;
  idx[axis] += face % 2 ? 1 : -1;
  if (idx[axis] < 0 || idx[axis] > limit[axis] || cell_class(loc.block, idx[0], idx[1], idx[2]) == 0)
    return std::numeric_limits<double>::infinity();
  loc.i = idx[0], loc.j = idx[1], loc.k = idx[2];
  double* coord[3] = {&loc.r, &loc.s, &loc.t};
  *coord[axis] = face % 2 ? 0.0 : 1.0;  // on the shared face, seen from the neighbour
  return cell_exit(loc.block, loc.i, loc.j, loc.k, p, u, eps, face ^ 1, face);
}

std::string CurvilinearGrid::describe() const {
  std::string s = "curvilinear, " + std::to_string(blocks_.size()) + (blocks_.size() == 1 ? " block " : " blocks ");
  for (std::size_t b = 0; b < blocks_.size() && b < 8; ++b) {
    const GridDims d = blocks_[b].dims;
    s += (b ? ", " : "") + std::to_string(d.nx) + "x" + std::to_string(d.ny) + "x" + std::to_string(d.nz);
  }
  if (blocks_.size() > 8) s += ", ...";
  s += ", cell edges " + g4(min_edge_) + " .. " + g4(max_edge_);
  return s;
}

}  // namespace flowscene

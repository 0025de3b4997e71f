#include "shape/section.h"

#include "shape/contour_bands.h"

#include <tbb/parallel_for.h>

#include <algorithm>
#include <bit>
#include <cmath>
#include <limits>
#include <map>
#include <unordered_map>

namespace flowscene {

SectionPlane axis_plane(const Bounds3& domain, int axis, double position) {
  const Point3 c = domain.min + domain.extent() * 0.5;
  double o[3] = {c.x, c.y, c.z};
  o[axis] = position;
  Vec3 n{0, 0, 0};
  if (axis == 0) n.x = 1;
  if (axis == 1) n.y = 1;
  if (axis == 2) n.z = 1;
  return {{o[0], o[1], o[2]}, n};
}

void plane_axes(const SectionPlane& plane, Vec3& u, Vec3& v) {
  const Vec3 n = plane.normal;
  if (n.y == 0 && n.z == 0) u = {0, 1, 0}, v = {0, 0, 1};
  else if (n.x == 0 && n.z == 0) u = {1, 0, 0}, v = {0, 0, 1};
  else if (n.x == 0 && n.y == 0) u = {1, 0, 0}, v = {0, 1, 0};
  else frame_around(normalize(n), u, v);
}

std::vector<Point3> plane_box_polygon(const SectionPlane& plane, const Bounds3& box) {
  const Vec3 n = normalize(plane.normal);
  auto side = [&](Point3 q) { return dot(q - plane.origin, n); };
  std::vector<Point3> hits;
  for (int c = 0; c < 8; ++c) {
    if (side(box.corner(c)) == 0) hits.push_back(box.corner(c));  // a corner on the plane
    for (int bit = 1; bit < 8; bit <<= 1) {
      if (c & bit) continue;  // each edge once, from its corner with the bit clear
      const Point3 a = box.corner(c), b = box.corner(c | bit);
      const double sa = side(a), sb = side(b);
      if ((sa < 0 && sb > 0) || (sa > 0 && sb < 0)) hits.push_back(a + (b - a) * (sa / (sa - sb)));
    }
  }
  // Crossings computed on different edges can coincide within rounding.
  std::vector<Point3> unique;
  for (const Point3& h : hits)
    if (std::none_of(unique.begin(), unique.end(), [&](const Point3& q) { return distance(q, h) <= 1e-12 * length(box.extent()); }))
      unique.push_back(h);
  if (unique.size() < 3) return {};
  Point3 centre{0, 0, 0};
  for (const Point3& q : unique) centre = centre + (q - Point3{0, 0, 0}) / double(unique.size());
  Vec3 u, v;
  plane_axes(plane, u, v);
  if (dot(cross(u, v), n) < 0) std::swap(u, v);  // order counter-clockwise about the normal
  std::sort(unique.begin(), unique.end(), [&](const Point3& a, const Point3& b) {
    return std::atan2(dot(a - centre, v), dot(a - centre, u)) < std::atan2(dot(b - centre, v), dot(b - centre, u));
  });
  return unique;
}

namespace {
// The plane's in-plane axes and the rectangle [ulo, uhi] x [vlo, vhi] (offsets
// from plane.origin along them) that covers its polygon in the domain.
struct PlaneRectangle {
  Vec3 u, v;
  double ulo = 1e300, uhi = -1e300, vlo = 1e300, vhi = -1e300;
};
PlaneRectangle covering_rectangle(const SectionPlane& plane, const std::vector<Point3>& polygon) {
  PlaneRectangle r;
  plane_axes(plane, r.u, r.v);
  for (const Point3& q : polygon) {
    const Vec3 d = q - plane.origin;
    r.ulo = std::min(r.ulo, dot(d, r.u)), r.uhi = std::max(r.uhi, dot(d, r.u));
    r.vlo = std::min(r.vlo, dot(d, r.v)), r.vhi = std::max(r.vhi, dot(d, r.v));
  }
  return r;
}
}  // namespace

void SectionGrid::range(double& lo, double& hi) const {
  lo = std::numeric_limits<double>::infinity(), hi = -lo;
  for (double x : values)
    if (std::isfinite(x)) lo = std::min(lo, x), hi = std::max(hi, x);
}

SectionGrid sample_section(const Field& field, Quantity quantity, const SectionPlane& plane, int resolution,
                           const Vec3& free_stream) {
  require_quantity(field, quantity);
  SectionGrid g;
  g.outline = plane_box_polygon(plane, field.bounds());
  if (g.outline.empty()) return g;
  const auto [u, v, ulo, uhi, vlo, vhi] = covering_rectangle(plane, g.outline);
  const double lu = uhi - ulo, lv = vhi - vlo, longer = std::max(lu, lv);
  resolution = std::max(resolution, 1);
  g.nu = std::max(2, int(std::lround(resolution * lu / longer)) + 1);
  g.nv = std::max(2, int(std::lround(resolution * lv / longer)) + 1);
  g.origin = plane.origin + u * ulo + v * vlo;
  g.du = u * (lu / (g.nu - 1));
  g.dv = v * (lv / (g.nv - 1));
  g.values.assign(std::size_t(g.nu) * std::size_t(g.nv), std::numeric_limits<double>::quiet_NaN());
  const Bounds3 b = field.bounds();
  tbb::parallel_for(0, g.nv, [&](int j) {
    for (int i = 0; i < g.nu; ++i) {
      Point3 q = g.position(i, j);
      // Nodes on the domain's faces: snap the rounding error of du, dv back inside.
      q = {std::clamp(q.x, b.min.x, b.max.x), std::clamp(q.y, b.min.y, b.max.y), std::clamp(q.z, b.min.z, b.max.z)};
      if (distance(q, g.position(i, j)) > 1e-9 * longer) continue;  // outside the domain
      if (auto x = evaluate_quantity(field, quantity, q, free_stream)) g.values[std::size_t(i) + std::size_t(g.nu) * std::size_t(j)] = *x;
    }
  });
  return g;
}

namespace {
// The two triangles of lattice quad (i, j), as lattice indices: (00, 10, 11) and
// (00, 11, 01), counter-clockwise about du x dv.
template <typename Visit>
void for_each_triangle(const SectionGrid& g, Visit visit) {
  for (int j = 0; j + 1 < g.nv; ++j)
    for (int i = 0; i + 1 < g.nu; ++i) {
      const std::size_t n00 = std::size_t(i) + std::size_t(g.nu) * std::size_t(j), n10 = n00 + 1,
                        n01 = n00 + std::size_t(g.nu), n11 = n01 + 1;
      visit(std::array<std::size_t, 3>{n00, n10, n11});
      visit(std::array<std::size_t, 3>{n00, n11, n01});
    }
}
Point3 node_position(const SectionGrid& g, std::size_t n) {
  return g.position(int(n % std::size_t(g.nu)), int(n / std::size_t(g.nu)));
}
}  // namespace

TriangleMesh banded_section_mesh(const SectionGrid& grid, const std::vector<double>& levels,
                                 const std::vector<Rgb>& colors) {
  TriangleMesh mesh;
  mesh.face_colors = true;
  std::vector<BandPolygon> polygons;
  // Band corners on shared edges are computed bit for bit alike (level_crossing),
  // so equal positions are one vertex: about a third of the vertices otherwise.
  struct Key {
    std::uint64_t x, y, z;
    bool operator==(const Key&) const = default;
  };
  struct KeyHash {
    std::size_t operator()(const Key& k) const {
      return std::size_t((k.x * 0x9E3779B97F4A7C15ull) ^ (k.y * 0xC2B2AE3D27D4EB4Full) ^ (k.z * 0x165667B19E3779F9ull));
    }
  };
  std::unordered_map<Key, std::uint32_t, KeyHash> vertex_of;
  auto vertex = [&](const Point3& q) {
    const Key k{std::bit_cast<std::uint64_t>(q.x), std::bit_cast<std::uint64_t>(q.y), std::bit_cast<std::uint64_t>(q.z)};
    auto [it, fresh] = vertex_of.emplace(k, std::uint32_t(mesh.positions.size()));
    if (fresh) mesh.positions.push_back(q);
    return it->second;
  };
  for_each_triangle(grid, [&](const std::array<std::size_t, 3>& t) {
    std::array<double, 3> f;
    std::array<Point3, 3> p;
    for (int k = 0; k < 3; ++k) {
      f[k] = grid.values[t[k]];
      if (!std::isfinite(f[k])) return;
      p[k] = node_position(grid, t[k]);
    }
    polygons.clear();
    split_into_bands(p, f, levels, polygons);
    for (const BandPolygon& poly : polygons) {
      std::array<std::uint32_t, 5> v;
      for (int k = 0; k < poly.count; ++k) v[std::size_t(k)] = vertex(poly.corners[std::size_t(k)]);
      for (int k = 1; k + 1 < poly.count; ++k) {  // a fan: the polygon is convex
        mesh.triangles.push_back({v[0], v[std::size_t(k)], v[std::size_t(k + 1)]});
        mesh.colors.push_back(colors[std::size_t(poly.band)]);
      }
    }
  });
  return mesh;
}

TriangleMesh smooth_section_mesh(const SectionGrid& grid, const std::function<Rgb(double)>& color_of) {
  TriangleMesh mesh;
  mesh.face_colors = false;
  std::vector<std::uint32_t> index(grid.values.size(), ~0u);
  for_each_triangle(grid, [&](const std::array<std::size_t, 3>& t) {
    for (int k = 0; k < 3; ++k)
      if (!std::isfinite(grid.values[t[k]])) return;
    std::array<std::uint32_t, 3> tri;
    for (int k = 0; k < 3; ++k) {
      if (index[t[k]] == ~0u) {
        index[t[k]] = std::uint32_t(mesh.positions.size());
        mesh.positions.push_back(node_position(grid, t[k]));
        mesh.colors.push_back(color_of(grid.values[t[k]]));
      }
      tri[std::size_t(k)] = index[t[k]];
    }
    mesh.triangles.push_back(tri);
  });
  return mesh;
}

CurveSet contour_lines(const SectionGrid& grid, const std::vector<double>& levels) {
  CurveSet out;
  for (std::size_t level = 0; level < levels.size(); ++level) {
    const double c = levels[level];
    // A crossing is named by its lattice edge (smaller node first); each triangle
    // the level cuts adds one segment between two crossings.
    using Edge = std::pair<std::size_t, std::size_t>;
    std::map<Edge, std::vector<Edge>> next;  // ordered: the chaining below is deterministic
    std::map<Edge, Point3> where;
    for_each_triangle(grid, [&](const std::array<std::size_t, 3>& t) {
      Edge ends[2];
      int found = 0;
      for (int k = 0; k < 3; ++k) {
        const std::size_t a = t[std::size_t(k)], b = t[std::size_t((k + 1) % 3)];
        const double fa = grid.values[a], fb = grid.values[b];
        if (!std::isfinite(fa) || !std::isfinite(fb)) return;
        if ((fa >= c) == (fb >= c)) continue;
        const Edge e{std::min(a, b), std::max(a, b)};
        if (found < 2) ends[found] = e;
        ++found;
        where.emplace(e, level_crossing(node_position(grid, a), fa, node_position(grid, b), fb, c));
      }
      if (found != 2) return;
      next[ends[0]].push_back(ends[1]);
      next[ends[1]].push_back(ends[0]);
    });
    // Chain: start at line ends (one neighbour) first, then close the loops.
    std::map<Edge, bool> used;
    auto walk = [&](Edge start) {
      std::vector<Point3> line{where[start]};
      used[start] = true;
      Edge at = start;
      for (;;) {
        auto it = std::find_if(next[at].begin(), next[at].end(), [&](const Edge& e) { return !used[e]; });
        if (it == next[at].end()) {
          // A loop closes onto its start.
          if (line.size() > 2 && std::find(next[at].begin(), next[at].end(), start) != next[at].end())
            line.push_back(where[start]);
          break;
        }
        at = *it;
        used[at] = true;
        line.push_back(where[at]);
      }
      if (line.size() < 2) return;
      for (const Point3& q : line) {
        out.positions.push_back(q);
        out.arc_length.push_back(0), out.speed.push_back(c), out.time.push_back(0);
      }
      out.offsets.push_back(std::uint32_t(out.positions.size()));
      out.seeds.push_back(line.front());
      out.termination.push_back(Termination::left_domain);
      out.termination_start.push_back(Termination::seed);
    };
    for (const auto& [e, n] : next)
      if (n.size() == 1 && !used[e]) walk(e);
    for (const auto& [e, n] : next)
      if (!used[e]) walk(e);
  }
  return out;
}

GlyphInstances section_arrows(const Field& field, const SectionPlane& plane, const ArrowPlotSpec& spec,
                              const std::function<Rgb(double, double)>& color_of) {
  GlyphInstances out;
  const std::vector<Point3> polygon = plane_box_polygon(plane, field.bounds());
  if (polygon.empty()) return out;
  const auto [u, v, ulo, uhi, vlo, vhi] = covering_rectangle(plane, polygon);
  const int nu = std::max(spec.nu, 2), nv = std::max(spec.nv, 2);
  const double hu = (uhi - ulo) / nu, hv = (vhi - vlo) / nv;
  double vmax = 0;
  for (int j = 0; j < nv; ++j)
    for (int i = 0; i < nu; ++i) {
      const Point3 tail = plane.origin + u * (ulo + (i + 0.5) * hu) + v * (vlo + (j + 0.5) * hv);
      const Sample s = field.sample(tail);
      if (s.status != SampleStatus::ok || !(length(s.v) > 0)) continue;
      out.position.push_back(tail);
      out.vector.push_back(s.v);
      vmax = std::max(vmax, length(s.v));
    }
  // The vectors are the field's so far; now their lengths and colours.
  const double scale = spec.scale > 0 ? spec.scale : (vmax > 0 ? 0.9 * std::min(hu, hv) / vmax : 0);
  for (Vec3& w : out.vector) {
    const double m = length(w);
    double len = scale * m;
    if (spec.max_length > 0) len = std::min(len, spec.max_length);
    out.color.push_back(color_of(m, vmax));
    w = w * (len / m);
  }
  return out;
}

GlyphInstances arrows_along_curves(const CurveSet& curves, const std::vector<Rgb>& point_colors, double spacing,
                                   double length_) {
  GlyphInstances out;
  if (!(spacing > 0) || !(length_ > 0)) return out;
  for (std::size_t c = 0; c < curves.curves(); ++c) {
    double next = 0.5 * spacing, walked = 0;
    for (std::size_t i = curves.begin(c); i + 1 < curves.end(c); ++i) {
      const Point3 a = curves.positions[i], b = curves.positions[i + 1];
      const double seg = distance(a, b);
      while (seg > 0 && next <= walked + seg) {
        const double s = (next - walked) / seg;
        const Point3 at = a + (b - a) * s;
        const Vec3 dir = (b - a) / seg;
        out.position.push_back(at - dir * (0.5 * length_));
        out.vector.push_back(dir * length_);
        const Rgb& ca = point_colors[i];
        const Rgb& cb = point_colors[i + 1];
        out.color.push_back({ca[0] + s * (cb[0] - ca[0]), ca[1] + s * (cb[1] - ca[1]), ca[2] + s * (cb[2] - ca[2])});
        next += spacing;
      }
      walked += seg;
    }
  }
  return out;
}

namespace {
// A ring of `sides` vertices of radius r at height z; returns the first index.
std::uint32_t add_ring(TriangleMesh& m, int sides, double r, double z) {
  const auto first = std::uint32_t(m.positions.size());
  for (int s = 0; s < sides; ++s) {
    const double phi = 2 * M_PI * s / sides;
    m.positions.push_back({r * std::cos(phi), r * std::sin(phi), z});
  }
  return first;
}
void add_band(TriangleMesh& m, int sides, std::uint32_t lower, std::uint32_t upper) {
  for (int s = 0; s < sides; ++s) {
    const auto a = std::uint32_t(s), b = std::uint32_t((s + 1) % sides);
    m.triangles.push_back({lower + a, lower + b, upper + b});
    m.triangles.push_back({lower + a, upper + b, upper + a});
  }
}
void add_cap(TriangleMesh& m, int sides, std::uint32_t ring, Point3 centre, bool facing_up) {
  const auto c = std::uint32_t(m.positions.size());
  m.positions.push_back(centre);
  for (int s = 0; s < sides; ++s) {
    const auto a = ring + std::uint32_t(s), b = ring + std::uint32_t((s + 1) % sides);
    if (facing_up) m.triangles.push_back({c, a, b});
    else m.triangles.push_back({c, b, a});
  }
}
void finish_shape(TriangleMesh& m) {
  m.face_colors = false;
  m.colors.assign(m.positions.size(), Rgb{1, 1, 1});
}
}  // namespace

TriangleMesh arrow_shape(int sides, double shaft_radius, double head_length, double head_radius) {
  TriangleMesh m;
  sides = std::max(sides, 3);
  const double neck = 1.0 - head_length;
  const std::uint32_t base = add_ring(m, sides, shaft_radius, 0.0);
  const std::uint32_t top = add_ring(m, sides, shaft_radius, neck);
  add_band(m, sides, base, top);
  add_cap(m, sides, base, {0, 0, 0}, false);
  const std::uint32_t head = add_ring(m, sides, head_radius, neck);
  add_band(m, sides, top, head);  // the annulus under the head (flat: both rings at z = neck)
  const auto tip = std::uint32_t(m.positions.size());
  m.positions.push_back({0, 0, 1});
  for (int s = 0; s < sides; ++s)
    m.triangles.push_back({head + std::uint32_t(s), head + std::uint32_t((s + 1) % sides), tip});
  finish_shape(m);
  return m;
}

TriangleMesh cone_shape(int sides, double radius) {
  TriangleMesh m;
  sides = std::max(sides, 3);
  const std::uint32_t base = add_ring(m, sides, radius, 0.0);
  add_cap(m, sides, base, {0, 0, 0}, false);
  const auto tip = std::uint32_t(m.positions.size());
  m.positions.push_back({0, 0, 1});
  for (int s = 0; s < sides; ++s)
    m.triangles.push_back({base + std::uint32_t(s), base + std::uint32_t((s + 1) % sides), tip});
  finish_shape(m);
  return m;
}

namespace {
void add_polyline(CurveSet& out, const std::vector<Point3>& points) {
  for (const Point3& q : points) {
    out.positions.push_back(q);
    out.arc_length.push_back(0), out.speed.push_back(0), out.time.push_back(0);
  }
  out.offsets.push_back(std::uint32_t(out.positions.size()));
  out.seeds.push_back(points.front());
  out.termination.push_back(Termination::max_length);
  out.termination_start.push_back(Termination::seed);
}
}  // namespace

CurveSet box_edges(const Bounds3& box) {
  CurveSet out;
  for (int c = 0; c < 8; ++c)
    for (int bit = 1; bit < 8; bit <<= 1)
      if (!(c & bit)) add_polyline(out, {box.corner(c), box.corner(c | bit)});
  return out;
}

CurveSet closed_polyline(const std::vector<Point3>& corners) {
  CurveSet out;
  if (corners.size() < 2) return out;
  std::vector<Point3> loop = corners;
  loop.push_back(corners.front());
  add_polyline(out, loop);
  return out;
}

}  // namespace flowscene

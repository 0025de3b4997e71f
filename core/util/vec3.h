// Points and vectors in world space, double precision.
//
// Point3 and Vec3 are distinct types on purpose: a point minus a point is a
// vector, a point plus a vector is a point, and a transform can never translate a
// velocity by accident. Integration state is double (DESIGN.md); stored fields and
// volumes are float.
#pragma once

#include <cmath>

namespace flowscene {

struct Vec3 {
  double x = 0, y = 0, z = 0;

  constexpr Vec3() = default;
  constexpr Vec3(double x_, double y_, double z_) : x(x_), y(y_), z(z_) {}

  constexpr double operator[](int i) const { return i == 0 ? x : (i == 1 ? y : z); }
  constexpr Vec3 operator+(Vec3 o) const { return {x + o.x, y + o.y, z + o.z}; }
  constexpr Vec3 operator-(Vec3 o) const { return {x - o.x, y - o.y, z - o.z}; }
  constexpr Vec3 operator-() const { return {-x, -y, -z}; }
  constexpr Vec3 operator*(double s) const { return {x * s, y * s, z * s}; }
  constexpr Vec3 operator/(double s) const { return {x / s, y / s, z / s}; }
  constexpr Vec3& operator+=(Vec3 o) { x += o.x; y += o.y; z += o.z; return *this; }
};

constexpr Vec3 operator*(double s, Vec3 v) { return v * s; }
constexpr double dot(Vec3 a, Vec3 b) { return a.x * b.x + a.y * b.y + a.z * b.z; }
constexpr Vec3 cross(Vec3 a, Vec3 b) {
  return {a.y * b.z - a.z * b.y, a.z * b.x - a.x * b.z, a.x * b.y - a.y * b.x};
}
inline double length(Vec3 v) { return std::sqrt(dot(v, v)); }
inline Vec3 normalize(Vec3 v) {
  double l = length(v);
  return l > 0 ? v / l : Vec3{};
}
inline bool is_finite(Vec3 v) { return std::isfinite(v.x) && std::isfinite(v.y) && std::isfinite(v.z); }

struct Point3 {
  double x = 0, y = 0, z = 0;

  constexpr Point3() = default;
  constexpr Point3(double x_, double y_, double z_) : x(x_), y(y_), z(z_) {}

  constexpr double operator[](int i) const { return i == 0 ? x : (i == 1 ? y : z); }
  constexpr Point3 operator+(Vec3 v) const { return {x + v.x, y + v.y, z + v.z}; }
  constexpr Point3 operator-(Vec3 v) const { return {x - v.x, y - v.y, z - v.z}; }
  constexpr Vec3 operator-(Point3 p) const { return {x - p.x, y - p.y, z - p.z}; }
};

inline double distance(Point3 a, Point3 b) { return length(a - b); }

// Distance from x to the segment [a, b] (a point when a == b).
inline double distance_to_segment(Point3 x, Point3 a, Point3 b) {
  const Vec3 ab = b - a;
  const double len2 = dot(ab, ab);
  double t = len2 > 0 ? dot(x - a, ab) / len2 : 0.0;
  t = t < 0 ? 0.0 : (t > 1 ? 1.0 : t);
  return distance(x, a + ab * t);
}

// A right-handed orthonormal frame (e1, e2, axis) around a unit axis; the same
// choice everywhere, so every renderer rolls a glyph the same way. Duff et al.
// (2017), "Building an orthonormal basis, revisited": continuous except at
// axis.z = -1 exactly, branch-free otherwise.
inline void frame_around(Vec3 axis, Vec3& e1, Vec3& e2) {
  const double sign = std::copysign(1.0, axis.z);
  const double a = -1.0 / (sign + axis.z);
  const double b = axis.x * axis.y * a;
  e1 = {1.0 + sign * axis.x * axis.x * a, sign * b, -sign * axis.x};
  e2 = {b, sign + axis.y * axis.y * a, -axis.y};
}

// Axis-aligned box in world units.
struct Bounds3 {
  Point3 min, max;

  constexpr bool contains(Point3 p) const {
    return p.x >= min.x && p.x <= max.x && p.y >= min.y && p.y <= max.y && p.z >= min.z &&
           p.z <= max.z;
  }
  constexpr Vec3 extent() const { return max - min; }
  constexpr Point3 center() const {
    return {(min.x + max.x) * 0.5, (min.y + max.y) * 0.5, (min.z + max.z) * 0.5};
  }
  // Corner c of 8: bit 0, 1, 2 set takes max instead of min on x, y, z.
  constexpr Point3 corner(int c) const {
    return {c & 1 ? max.x : min.x, c & 2 ? max.y : min.y, c & 4 ? max.z : min.z};
  }
};

}  // namespace flowscene

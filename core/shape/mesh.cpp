#include "shape/mesh.h"

#include <cmath>

namespace flowscene {

void TriangleMesh::add_polygon(const Point3* corners, int n, const Rgb& color) {
  const auto first = std::uint32_t(positions.size());
  for (int i = 0; i < n; ++i) positions.push_back(corners[i]);
  for (int i = 1; i + 1 < n; ++i) {
    triangles.push_back({first, first + std::uint32_t(i), first + std::uint32_t(i + 1)});
    colors.push_back(color);
  }
}

double TriangleMesh::area() const {
  double sum = 0;
  for (const auto& t : triangles)
    sum += 0.5 * length(cross(positions[t[1]] - positions[t[0]], positions[t[2]] - positions[t[0]]));
  return sum;
}

TriangleMesh place_instances(const TriangleMesh& shape, const GlyphInstances& instances) {
  TriangleMesh out;
  out.face_colors = true;
  out.positions.reserve(shape.positions.size() * instances.size());
  out.triangles.reserve(shape.triangles.size() * instances.size());
  out.colors.reserve(shape.triangles.size() * instances.size());
  for (std::size_t i = 0; i < instances.size(); ++i) {
    const double scale = length(instances.vector[i]);
    if (!(scale > 0)) continue;
    const Vec3 axis = instances.vector[i] / scale;
    Vec3 e1, e2;
    frame_around(axis, e1, e2);
    const auto first = std::uint32_t(out.positions.size());
    for (const Point3& q : shape.positions)
      out.positions.push_back(instances.position[i] + (e1 * q.x + e2 * q.y + axis * q.z) * scale);
    for (const auto& t : shape.triangles) {
      out.triangles.push_back({first + t[0], first + t[1], first + t[2]});
      out.colors.push_back(instances.color[i]);
    }
  }
  return out;
}

}  // namespace flowscene

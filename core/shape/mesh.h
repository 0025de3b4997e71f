// Triangle meshes and glyph instances: the surface shapes of a scene (sections,
// arrows, cones along streamlines), exported as they are to every renderer
// (docs/manifest.md, "Meshes" and "Glyphs").
#pragma once

#include "scene/manifest.h"
#include "util/vec3.h"

#include <array>
#include <cstdint>
#include <vector>

namespace flowscene {

struct TriangleMesh {
  std::vector<Point3> positions;                      // world units
  std::vector<std::array<std::uint32_t, 3>> triangles;  // vertex indices
  std::vector<Rgb> colors;                            // linear RGB, per triangle or per vertex
  bool face_colors = true;                            // colors[i] belongs to triangle i (else vertex i)

  // Appends a convex polygon as a fan of triangles of one colour (face_colors).
  void add_polygon(const Point3* corners, int n, const Rgb& color);
  double area() const;
};

// Many copies of one shape: instance i puts the shape's origin at position[i] and
// its +z axis onto vector[i] (uniform scale |vector[i]|).
struct GlyphInstances {
  std::vector<Point3> position;
  std::vector<Vec3> vector;
  std::vector<Rgb> color;
  std::size_t size() const { return position.size(); }
};


// The glyph shape transformed by each instance into one mesh, colours per face
// from the instance (what the reference caster intersects).
TriangleMesh place_instances(const TriangleMesh& shape, const GlyphInstances& instances);

}  // namespace flowscene

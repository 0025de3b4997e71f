// Cross-sections (seed 001): a plane through the domain, sampled on a lattice, its
// scalar shown as colour-filled contour bands or smooth colour, with contour lines
// and an outline; and arrow plots on a plane.
#pragma once

#include "field/derived_quantities.h"
#include "field/field.h"
#include "scene/manifest.h"
#include "shape/mesh.h"
#include "trace/curve_set.h"

#include <functional>
#include <optional>
#include <string>
#include <vector>

namespace flowscene {

// A plane through `origin` with unit normal `normal` (world units).
struct SectionPlane {
  Point3 origin;
  Vec3 normal{0, 0, 1};
};
// The plane normal to axis 0, 1 or 2 (x, y, z) at world coordinate `position`.
SectionPlane axis_plane(const Bounds3& domain, int axis, double position);

// In-plane axes: for a plane normal to x, y or z, the other two world axes in
// order (y, z), (x, z), (x, y); otherwise a right-handed frame around the normal.
void plane_axes(const SectionPlane& plane, Vec3& u, Vec3& v);

// The plane's part inside the box: a convex polygon of 3 to 6 corners (world), in
// order around the normal; empty when the plane misses the box.
std::vector<Point3> plane_box_polygon(const SectionPlane& plane, const Bounds3& box);

// Node (i, j) of an nu x nv lattice covering the polygon's bounding rectangle in
// the plane: position origin + i du + j dv; value NaN where the node lies outside
// the domain or the quantity cannot be evaluated.
struct SectionGrid {
  int nu = 0, nv = 0;
  Point3 origin;
  Vec3 du, dv;
  std::vector<double> values;  // nu * nv, i fastest
  std::vector<Point3> outline;  // the plane's polygon inside the domain
  Point3 position(int i, int j) const { return origin + du * double(i) + dv * double(j); }
  double value(int i, int j) const { return values[std::size_t(i) + std::size_t(nu) * std::size_t(j)]; }
  // Finite extremes of the values (lo > hi when none is finite).
  void range(double& lo, double& hi) const;
};

// Samples the quantity at (resolution + 1) nodes along the rectangle's longer side
// and proportionally many (at least 2) along the shorter one. Rows run in parallel;
// the values do not depend on the thread count.
SectionGrid sample_section(const Field& field, Quantity quantity, const SectionPlane& plane, int resolution,
                           const Vec3& free_stream = {});

// Banded contours: each lattice quad is split into two triangles and each
// triangle into its band polygons (shape/contour_bands.h); band k gets colors[k]
// (levels.size() + 1 colours). Triangles with a NaN corner are left out (holes).
TriangleMesh banded_section_mesh(const SectionGrid& grid, const std::vector<double>& levels,
                                 const std::vector<Rgb>& colors);

// Smooth colouring: the lattice's triangles with a colour per vertex.
TriangleMesh smooth_section_mesh(const SectionGrid& grid, const std::function<Rgb(double)>& color_of);

// Contour lines at the levels, chained into polylines (closed ones end where they
// start). Their points lie exactly on the band polygons' edges.
CurveSet contour_lines(const SectionGrid& grid, const std::vector<double>& levels);

// Arrow plot on the plane (seed 001, sec. 3.4 c): tails at the centres of an
// nu x nv grid of cells over the polygon's rectangle (at least 2 per direction),
// vectors interpolated from the field, glyph length = min(scale |v|, max_length).
// Tails outside the domain or where |v| = 0 or v is invalid get no arrow; each
// arrow's colour is color_of(|v|, the largest |v| of the plot).
struct ArrowPlotSpec {
  int nu = 12, nv = 12;
  double scale = 0;       // world length per unit |v|; 0: the longest arrow fills 0.9 of a cell
  double max_length = 0;  // world units; 0: no cap
};
GlyphInstances section_arrows(const Field& field, const SectionPlane& plane, const ArrowPlotSpec& spec,
                              const std::function<Rgb(double magnitude, double max_magnitude)>& color_of);

// Cones along curves (direction cues): one every `spacing` world units of arc
// length, the first half a spacing from the start, each `length` long and centred
// on its curve point, pointing downstream; colour interpolated from per-point colours.
GlyphInstances arrows_along_curves(const CurveSet& curves, const std::vector<Rgb>& point_colors, double spacing,
                                   double length);

// The unit glyphs, bodies of revolution about +z from z = 0 to z = 1 with `sides`
// facets: an arrow (a shaft of radius shaft_radius up to 1 - head_length, then a
// cone of base radius head_radius) and a cone (base radius `radius` at z = 0).
TriangleMesh arrow_shape(int sides = 16, double shaft_radius = 0.035, double head_length = 0.3,
                         double head_radius = 0.1);
TriangleMesh cone_shape(int sides = 16, double radius = 0.3);

// The 12 edges of a box, one two-point curve each, for drawing the domain as thin tubes.
CurveSet box_edges(const Bounds3& box);
// A closed polygon as one polyline (its first point repeated at the end).
CurveSet closed_polyline(const std::vector<Point3>& corners);

}  // namespace flowscene

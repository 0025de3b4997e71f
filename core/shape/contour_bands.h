// Colour-filled contours done exactly (seed 001, sec. 3.4 b, CfillTriangle): a
// scalar linear over a triangle is cut into the polygons between consecutive
// contour levels. A triangle cut by a band [lo, hi] is the intersection of a
// triangle and a slab, so each polygon has at most five vertices, as the seed notes.
#pragma once

#include "util/vec3.h"

#include <array>
#include <vector>

namespace flowscene {

// Bands of `levels` (the interior contour values, increasing): band k covers
// [levels[k-1], levels[k]], band 0 reaches down to -inf and the last band
// (levels.size()) up to +inf, so every value has a band.
struct BandPolygon {
  int band = 0;
  int count = 0;  // 3 to 5
  std::array<Point3, 5> corners;
};

// Appends the non-empty band polygons of the triangle (p, f), corners in the
// triangle's winding. A point where an edge crosses a level is computed from the
// edge's ends in a fixed order (the lexicographically smaller end first), so
// triangles sharing an edge and bands sharing a level meet bit for bit: no cracks.
void split_into_bands(const std::array<Point3, 3>& p, const std::array<double, 3>& f,
                      const std::vector<double>& levels, std::vector<BandPolygon>& out);

// The point where the linear scalar along the edge (a, fa)-(b, fb) equals c, in
// the same fixed order (contour lines use it too, so lines lie on band edges).
Point3 level_crossing(Point3 a, double fa, Point3 b, double fb, double c);

// Interior levels for n equal bands over [lo, hi]: lo + k (hi - lo) / n, k = 1..n-1.
std::vector<double> equal_band_levels(double lo, double hi, int n);

}  // namespace flowscene

// Stream ribbons: a flat strip along each streamline whose twist shows the flow's
// rotation about it, drawn as triangles by every renderer.
//
// A ribbon of width w is the segment of half-width w/2 across the streamline along
// a direction r(s) perpendicular to the tangent. r starts as the curve's
// rotation-minimizing frame vector U at the first point and turns about the
// tangent, relative to that frame (which does not turn about the tangent itself),
// at half the streamwise vorticity per unit time: a fluid element's angular
// velocity is omega / 2, so
//   d theta / ds = (omega . t) / (2 |v|)
// per unit arc length (Ueng, Sikorski & Ma, "Efficient streamline, streamribbon,
// and streamtube constructions on unstructured grids", IEEE TVCG 2(2), 1996;
// Pagendarm & Walter's streamwise vorticity). Integrated with the trapezoid rule
// between points; where the velocity gradient cannot be evaluated (at the domain's
// edge) the ribbon keeps its angle.
#pragma once

#include "field/field.h"
#include "shape/mesh.h"
#include "trace/curve_set.h"

#include <vector>

namespace flowscene {

struct RibbonParams {
  double width = 0.02;  // world units
  bool twist = true;    // false: the ribbon follows the rotation-minimizing frame
};

struct Ribbons {
  TriangleMesh mesh;           // per-vertex colours; two vertices per curve point
  std::vector<double> angle;   // per curve point: theta, radians from the frame's U
};

// colors: one per curve point. Curves with fewer than 2 points make no ribbon.
Ribbons make_stream_ribbons(const Field& field, const CurveSet& curves, const std::vector<Rgb>& colors,
                            const RibbonParams& params);

}  // namespace flowscene

// Curve simplification to what the image can show: Douglas & Peucker (1973) with
// a tolerance that follows the pixel footprint, so a curve keeps a point only if
// dropping it would move the line by more than a fraction of a pixel where it is
// seen. The achieved error is measured, not assumed.
#pragma once

#include "render/camera.h"
#include "scene/manifest.h"
#include "trace/curve_set.h"

#include <cstdint>
#include <functional>
#include <span>
#include <vector>

namespace flowscene {

// World size of one pixel at world point p for this camera and image width.
double pixel_footprint(const CameraDesc& camera, int width, Point3 p);

// Indices (into points) of the points of [first, last) to keep: first and last
// always, and any point whose distance to the kept polyline would exceed
// tolerance(point). Iterative, so long curves cannot overflow the stack.
std::vector<std::uint32_t> douglas_peucker(std::span<const Point3> points, std::size_t first, std::size_t last,
                                           const std::function<double(Point3)>& tolerance);
// The same with one tolerance for every point (faster: no call per point).
std::vector<std::uint32_t> douglas_peucker(std::span<const Point3> points, std::size_t first, std::size_t last,
                                           double tolerance);

struct SimplifyReport {
  std::size_t points_before = 0, points_after = 0;
  double max_error_world = 0;   // largest distance of a dropped point to the kept polyline
  double max_error_pixels = 0;  // the same in pixels where each dropped point is seen
};

// The kept indices of every curve of `curves` (in order), for a tolerance of
// `pixels` pixel footprints, and the measured error.
std::vector<std::uint32_t> simplify_for_image(const CurveSet& curves, const CameraDesc& camera, int width,
                                              double pixels, SimplifyReport& report);

}  // namespace flowscene

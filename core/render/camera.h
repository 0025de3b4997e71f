// The pinhole camera shared by all three renderers.
//
// Conventions, matched by the Blender add-on (sensor_fit HORIZONTAL, angle = fov)
// and the POV-Ray template (angle = fov, right = x * aspect): fov is the full
// horizontal field of view; pixel (i, j) with j = 0 at the top row is sampled over
// the square [i, i+1] x [j, j+1], its centre at (i + 1/2, j + 1/2).
#pragma once

#include "scene/manifest.h"

#include <cmath>
#include <numbers>

namespace flowscene {

class PinholeCamera {
 public:
  PinholeCamera(const CameraDesc& desc, int width, int height) : origin_(desc.position), width_(width), height_(height) {
    forward_ = normalize(desc.look_at - desc.position);
    right_ = normalize(cross(forward_, desc.up));
    up_ = cross(right_, forward_);
    tan_half_ = std::tan(desc.fov_deg * std::numbers::pi / 360.0);
  }

  Point3 origin() const { return origin_; }

  // Unit ray direction through image position (px, py) in pixels from the top-left.
  Vec3 direction(double px, double py) const {
    double sx = (2.0 * px / width_ - 1.0) * tan_half_;
    double sy = (1.0 - 2.0 * py / height_) * tan_half_ * double(height_) / double(width_);
    return normalize(forward_ + right_ * sx + up_ * sy);
  }

  // The world point at distance `depth` along the view axis that image position
  // (px, py) shows: where a plane just in front of the camera must put a texel.
  Point3 image_plane_point(double px, double py, double depth) const {
    double sx = (2.0 * px / width_ - 1.0) * tan_half_;
    double sy = (1.0 - 2.0 * py / height_) * tan_half_ * double(height_) / double(width_);
    return origin_ + (forward_ + right_ * sx + up_ * sy) * depth;
  }
  Vec3 forward() const { return forward_; }

  // Image position of world point p (pixels from the top-left); false behind the camera.
  bool project(Point3 p, double& px, double& py) const {
    Vec3 d = p - origin_;
    double z = dot(d, forward_);
    if (z <= 0) return false;
    double sx = dot(d, right_) / z / tan_half_;
    double sy = dot(d, up_) / z / (tan_half_ * double(height_) / double(width_));
    px = (sx + 1.0) * 0.5 * width_;
    py = (1.0 - sy) * 0.5 * height_;
    return true;
  }

 private:
  Point3 origin_;
  Vec3 forward_, right_, up_;
  double tan_half_ = 1;
  int width_, height_;
};

}  // namespace flowscene

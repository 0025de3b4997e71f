// The camera shared by all three renderers: perspective or orthographic.
//
// Conventions, matched by the Blender add-on (sensor_fit HORIZONTAL; angle = fov,
// or ortho_scale = ortho_width) and the POV-Ray template (angle = fov and right =
// x * aspect, or an orthographic camera whose right vector is ortho_width long):
// fov and ortho_width span the picture horizontally; pixel (i, j) with j = 0 at the
// top row is sampled over the square [i, i+1] x [j, j+1], its centre at
// (i + 1/2, j + 1/2). An orthographic camera's rays start on the plane through
// `position` normal to the view and run parallel to it. A lens shift moves the
// picture across the image plane (Blender's shift_x, shift_y: fractions of the
// picture's larger side); look_at then lies off the picture's centre.
#pragma once

#include "scene/manifest.h"

#include <algorithm>
#include <cmath>
#include <numbers>

namespace flowscene {

// (u, v) in [0, 1)^2 onto the unit disc by Shirley & Chiu's concentric map
// ("A low distortion map between disk and square", 1997): a stratified grid of
// (u, v) stays stratified on the disc.
inline void concentric_disc(double u, double v, double& x, double& y) {
  const double a = 2 * u - 1, b = 2 * v - 1;
  if (a == 0 && b == 0) {
    x = y = 0;
    return;
  }
  double r, phi;
  if (std::fabs(a) > std::fabs(b)) r = a, phi = std::numbers::pi / 4 * (b / a);
  else r = b, phi = std::numbers::pi / 2 - std::numbers::pi / 4 * (a / b);
  x = r * std::cos(phi), y = r * std::sin(phi);
}

struct CameraRay {
  Point3 origin;
  Vec3 direction;  // unit length
};

class Camera {
 public:
  Camera(const CameraDesc& desc, int width, int height)
      : origin_(desc.position),
        width_(width),
        height_(height),
        orthographic_(desc.orthographic),
        aperture_(desc.orthographic ? 0.0 : desc.aperture_radius),
        focus_(desc.focus()) {
    forward_ = normalize(desc.look_at - desc.position);
    right_ = normalize(cross(forward_, desc.up));
    up_ = cross(right_, forward_);
    // Half the picture's width: at unit distance (perspective) or in world units.
    half_width_ = orthographic_ ? 0.5 * desc.ortho_width : std::tan(desc.fov_deg * std::numbers::pi / 360.0);
    // Lens shift in fractions of the larger side, as Blender measures it.
    const double larger = 2.0 * half_width_ * double(std::max(width, height)) / double(width);
    offset_x_ = desc.shift_x * larger, offset_y_ = desc.shift_y * larger;
  }

  bool orthographic() const { return orthographic_; }
  bool depth_of_field() const { return aperture_ > 0; }

  // Through a thin lens (CameraDesc): the ray from lens point (lens_u, lens_v) in
  // [0, 1)^2 (mapped onto the aperture disc) through the point of the focus plane
  // that the pinhole ray through (px, py) meets. Without an aperture, ray(px, py).
  CameraRay ray(double px, double py, double lens_u, double lens_v) const {
    const CameraRay pinhole = ray(px, py);
    if (aperture_ <= 0) return pinhole;
    const Point3 focus_point = origin_ + pinhole.direction * (focus_ / dot(pinhole.direction, forward_));
    double x, y;
    concentric_disc(lens_u, lens_v, x, y);
    const Point3 lens_point = origin_ + (right_ * x + up_ * y) * aperture_;
    return {lens_point, normalize(focus_point - lens_point)};
  }

  // The ray through image position (px, py) in pixels from the top-left.
  CameraRay ray(double px, double py) const {
    const double sx = screen_x(px), sy = screen_y(py);
    if (orthographic_) return {origin_ + right_ * sx + up_ * sy, forward_};
    return {origin_, normalize(forward_ + right_ * sx + up_ * sy)};
  }

  // The world point at distance `depth` along the view axis that image position
  // (px, py) shows: where a plane just in front of the camera must put a texel.
  Point3 image_plane_point(double px, double py, double depth) const {
    const double scale = orthographic_ ? 1.0 : depth;
    return origin_ + forward_ * depth + (right_ * screen_x(px) + up_ * screen_y(py)) * scale;
  }
  Vec3 forward() const { return forward_; }

  // Image position of world point p (pixels from the top-left); false behind the camera.
  bool project(Point3 p, double& px, double& py) const {
    const Vec3 d = p - origin_;
    const double z = dot(d, forward_);
    if (z <= 0) return false;
    const double scale = orthographic_ ? 1.0 : z;
    const double sx = (dot(d, right_) / scale - offset_x_) / half_width_;
    const double sy = (dot(d, up_) / scale - offset_y_) / (half_width_ * double(height_) / double(width_));
    px = (sx + 1.0) * 0.5 * width_;
    py = (1.0 - sy) * 0.5 * height_;
    return true;
  }

 private:
  double screen_x(double px) const { return (2.0 * px / width_ - 1.0) * half_width_ + offset_x_; }
  double screen_y(double py) const {
    return (1.0 - 2.0 * py / height_) * half_width_ * double(height_) / double(width_) + offset_y_;
  }

  Point3 origin_;
  Vec3 forward_, right_, up_;
  double half_width_ = 1, offset_x_ = 0, offset_y_ = 0;
  int width_, height_;
  bool orthographic_ = false;
  double aperture_ = 0, focus_ = 1;
};

}  // namespace flowscene

#include "shape/vector_color.h"

#include "shape/colormap.h"

#include <algorithm>
#include <cmath>
#include <numbers>

namespace flowscene {

HlsMapping HlsMapping::about(Vec3 axis) {
  HlsMapping m;
  m.axis = normalize(axis);
  const Vec3 world[3] = {{1, 0, 0}, {0, 1, 0}, {0, 0, 1}};
  const Vec3* least = &world[0];
  for (const Vec3& w : world)
    if (std::fabs(dot(w, m.axis)) < std::fabs(dot(*least, m.axis))) least = &w;
  m.reference = *least;
  return m;
}

Rgb hls_to_rgb(double h, double l, double s) {
  if (s <= 0) return {l, l, l};
  const double m2 = l <= 0.5 ? l * (1 + s) : l + s - l * s;
  const double m1 = 2 * l - m2;
  auto channel = [&](double hue) {
    hue = std::fmod(hue, 360.0);
    if (hue < 0) hue += 360.0;
    if (hue < 60) return m1 + (m2 - m1) * hue / 60;
    if (hue < 180) return m2;
    if (hue < 240) return m1 + (m2 - m1) * (240 - hue) / 60;
    return m1;
  };
  return {channel(h + 120), channel(h), channel(h - 120)};
}

Rgb vector_hls_srgb(Vec3 v, const HlsMapping& m) {
  const double len = length(v);
  if (!(len > 0)) return {m.lightness, m.lightness, m.lightness};
  const Vec3 u = v / len;
  const double along = std::clamp(dot(u, m.axis), -1.0, 1.0);
  const double angle = std::acos(along) * 180.0 / std::numbers::pi;  // 0..180
  // Azimuth in the plane across the axis, from the reference direction.
  const Vec3 e1 = normalize(m.reference - m.axis * dot(m.reference, m.axis));
  const Vec3 e2 = cross(m.axis, e1);
  double azimuth = std::atan2(dot(u, e2), dot(u, e1)) * 180.0 / std::numbers::pi;
  if (azimuth < 0) azimuth += 360.0;
  return hls_to_rgb(azimuth, m.lightness, angle / 180.0);
}

Rgb vector_hls_linear(Vec3 v, const HlsMapping& m) {
  const Rgb c = vector_hls_srgb(v, m);
  return {srgb_to_linear(c[0]), srgb_to_linear(c[1]), srgb_to_linear(c[2])};
}

Image hls_legend(const HlsMapping& m, const TransferTable& opacity, int size) {
  const int bar = size / 4, gap = size / 16;
  Image img(size + gap + bar, size);
  for (float& v : img.rgba) v = 1.0f;
  const Vec3 e1 = normalize(m.reference - m.axis * dot(m.reference, m.axis));
  const Vec3 e2 = cross(m.axis, e1);
  const double r = 0.5 * size - 2;
  for (int y = 0; y < size; ++y)
    for (int x = 0; x < size; ++x) {
      const double dx = (x + 0.5 - 0.5 * size) / r, dy = (0.5 * size - (y + 0.5)) / r;
      const double rho = std::hypot(dx, dy);
      if (rho > 1) continue;
      // The direction at angle rho * 180 degrees from the axis, azimuth atan2(dy, dx).
      const double polar = rho * std::numbers::pi, az = std::atan2(dy, dx);
      const Vec3 d = m.axis * std::cos(polar) + (e1 * std::cos(az) + e2 * std::sin(az)) * std::sin(polar);
      const Rgb c = vector_hls_linear(d, m);
      float* p = img.pixel(x, y);
      p[0] = float(c[0]), p[1] = float(c[1]), p[2] = float(c[2]);
    }
  // The bar: magnitude from 0 (bottom) to the range's top, drawn as opacity over white.
  for (int y = 0; y < size; ++y) {
    const double t = 1.0 - (y + 0.5) / size;
    const float shade = float(1.0 - opacity.absorption_at(t));
    for (int x = size + gap; x < size + gap + bar; ++x) {
      float* p = img.pixel(x, y);
      p[0] = p[1] = p[2] = shade;
    }
  }
  return img;
}

}  // namespace flowscene

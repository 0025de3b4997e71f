#include "shape/appearance_texture.h"

#include "shape/colormap.h"
#include "shape/vector_color.h"
#include "util/errors.h"
#include "util/hash.h"

#include <algorithm>
#include <cmath>
#include <numeric>
#include <vector>

namespace flowscene {

namespace {

constexpr int cones_slices = 16;

void put(Image& im, int x, int y, Rgb c, double a) {
  float* px = im.pixel(x, y);
  px[0] = float(c[0]), px[1] = float(c[1]), px[2] = float(c[2]), px[3] = float(a);
}

// Across stripe coordinate of column x: -1 .. 1 over the part a line spans.
double across(int x, int width, int stripes, int& stripe) {
  const double f = (x + 0.5) / width * stripes;
  stripe = std::min(stripes - 1, int(f));
  return 2.0 * (f - stripe) - 1.0;
}

// (a) LIC: white noise convolved along v with a box kernel of half-length K,
// cyclic in v so the texture repeats along the flow (Cabral & Leedom 1993).
AppearanceTexture lic_texture(int stripes, int size, std::uint64_t seed) {
  AppearanceTexture t;
  t.stripes = stripes;
  t.image = Image(size, size);
  const int K = std::max(2, size / 16);
  for (int x = 0; x < size; ++x) {
    std::vector<double> noise(static_cast<std::size_t>(size));
    for (int y = 0; y < size; ++y) noise[std::size_t(y)] = hash01(x, y, 0, seed);
    for (int y = 0; y < size; ++y) {
      double sum = 0;
      for (int k = -K; k <= K; ++k) sum += noise[std::size_t(((y + k) % size + size) % size)];
      // Box-filtered white noise has variance 1 / (12 (2K + 1)): stretch it back
      // to a visible contrast about mid grey.
      const double g = std::clamp(0.5 + (sum / (2 * K + 1) - 0.5) * std::sqrt(12.0 * (2 * K + 1)) * 0.22, 0.0, 1.0);
      const double lin = srgb_to_linear(g);
      put(t.image, x, y, {lin, lin, lin}, 1.0);
    }
  }
  return t;
}

// (b) Illuminated streamtubes: each stripe a cylinder seen from the front, lit
// from the upper left: ambient + diffuse + a white highlight.
AppearanceTexture streamtube_texture(int stripes, int size) {
  AppearanceTexture t;
  t.stripes = stripes;
  t.image = Image(size, size);
  const double lx = -0.45, lz = std::sqrt(1 - lx * lx);  // light in the tube's cross-section plane
  for (int x = 0; x < size; ++x) {
    int s;
    const double a = std::clamp(across(x, size, stripes, s), -1.0, 1.0);
    const double nz = std::sqrt(std::max(0.0, 1 - a * a));
    const double diffuse = std::max(0.0, a * lx + nz * lz);
    const double hx = lx, hz = lz + 1, hl = std::hypot(hx, hz);  // halfway between light and eye (0, 1)
    const double spec = std::pow(std::max(0.0, (a * hx + nz * hz) / hl), 40.0);
    const Rgb base = stripe_color(s, stripes);
    Rgb c;
    for (int k = 0; k < 3; ++k) c[k] = std::min(1.0, base[k] * (0.15 + 0.85 * diffuse) + 0.6 * spec);
    for (int y = 0; y < size; ++y) put(t.image, x, y, c, 1.0);
  }
  return t;
}

// (c) Line-bundle strokes (fig 3.18 c): short strokes along v on a transparent
// ground, opaque at the head (downstream, larger v) and fading to the tail.
AppearanceTexture strokes_texture(int stripes, int size, std::uint64_t seed) {
  AppearanceTexture t;
  t.stripes = stripes;
  t.image = Image(size, size);
  const int columns_per_stroke = std::max(2, size / (stripes * 4));  // about four strokes across a stripe
  for (int x0 = 0; x0 < size; x0 += columns_per_stroke) {
    for (int n = 0; n < 2; ++n) {  // two strokes per column band, staggered
      const double start = hash01(x0, n, 1, seed) * size;
      const double len = (0.25 + 0.2 * hash01(x0, n, 2, seed)) * size;
      int s;
      across(x0, size, stripes, s);
      const Rgb base = stripe_color(s, stripes);
      const Rgb c{0.25 + 0.75 * base[0], 0.25 + 0.75 * base[1], 0.25 + 0.75 * base[2]};
      for (int dy = 0; dy < int(len); ++dy) {
        const int y = (int(start) + dy) % size;
        const double alpha = std::pow((dy + 0.5) / len, 1.5);  // tail transparent, head opaque
        for (int x = x0; x < std::min(size, x0 + columns_per_stroke - 1); ++x) {
          // Rows from the top: larger v is higher up, so the head is drawn above.
          const int row = size - 1 - y;
          float* px = t.image.pixel(x, row);
          if (alpha > px[3]) put(t.image, x, row, c, alpha);
        }
      }
    }
  }
  return t;
}

// (d) Cone glyphs: a 3D texture over (u, w) across the line and v along it; one
// solid cone per repeat of v, base upstream, apex downstream, shaded by its
// surface's facing.
AppearanceTexture cones_texture(int stripes, int size) {
  AppearanceTexture t;
  t.stripes = stripes;
  const int across_texels = std::max(stripes * 4, size / 2);
  t.slices = cones_slices;
  t.image = Image(across_texels * t.slices, size);
  for (int k = 0; k < t.slices; ++k) {
    const double w = 2.0 * (k + 0.5) / t.slices - 1.0;
    for (int x = 0; x < across_texels; ++x) {
      int s;
      const double a = across(x, across_texels, stripes, s);
      const double rho = std::hypot(a, w);
      const Rgb base = stripe_color(s, stripes);
      for (int y = 0; y < size; ++y) {
        const double v = (y + 0.5) / size;                  // up the slice: downstream
        const double radius = 0.95 * (1.0 - v);             // the cone narrows to its apex
        const bool inside = rho <= radius;
        const double facing = radius > 0 ? std::sqrt(std::max(0.0, 1 - (rho / radius) * (rho / radius))) : 0;
        Rgb c;
        for (int m = 0; m < 3; ++m) c[m] = base[m] * (0.35 + 0.65 * facing);
        put(t.image, k * across_texels + x, size - 1 - y, inside ? c : Rgb{0, 0, 0}, inside ? 1.0 : 0.0);
      }
    }
  }
  return t;
}

}  // namespace

bool is_builtin_appearance(const std::string& name) {
  return name == "lic" || name == "streamtube" || name == "strokes" || name == "cones";
}

Rgb stripe_color(int stripe, int stripes) {
  // A stride near the golden section of the wheel, co-prime with the count so
  // every stripe gets its own hue.
  int step = std::max(1, int(std::lround(0.382 * stripes)));
  while (std::gcd(step, stripes) != 1) ++step;
  const double hue = 360.0 * double((stripe * step) % stripes) / stripes;
  const Rgb c = hls_to_rgb(hue, 0.5, 0.95);
  return {srgb_to_linear(c[0]), srgb_to_linear(c[1]), srgb_to_linear(c[2])};
}

int appearance_slices(const std::string& name, int image_slices) {
  if (!is_builtin_appearance(name)) return image_slices;
  return name == "cones" ? cones_slices : 1;
}

AppearanceTexture builtin_appearance(const std::string& name, int stripes, int size, std::uint64_t seed) {
  if (stripes < 1 || stripes > 256) throw UsageError("appearance: stripes must lie within [1, 256]");
  if (size < 16 || size > 4096) throw UsageError("appearance: size must lie within [16, 4096]");
  if (name == "lic") return lic_texture(stripes, size, seed);
  if (name == "streamtube") return streamtube_texture(stripes, size);
  if (name == "strokes") return strokes_texture(stripes, size, seed);
  if (name == "cones") return cones_texture(stripes, size);
  throw UsageError("unknown appearance '" + name + "' (lic, streamtube, strokes, cones, or an image file)");
}

}  // namespace flowscene

// Appearance textures (seed 003, sec. 3.3.6, fig 3.18): what a trace volume looks
// like, chosen after the volume is made. The trace tuple (u, v, w) = (trace_id,
// trace_param, trace_id2) is the texture coordinate.
//
// Layout: `slices` images of slice_width x height side by side (an atlas of a 3D
// texture; one slice is a 2D texture). u runs across a slice in `stripes` stripes
// (one per streamline identifier, shape/thick_line.h), v runs up the slice (the
// flow direction, repeating), w picks the slice (nearest). Colours are stored
// sRGB-encoded with straight alpha, as every renderer reads a PNG.
#pragma once

#include "render/image.h"
#include "scene/manifest.h"

#include <algorithm>
#include <array>
#include <cstring>
#include <cmath>
#include <string>

namespace flowscene {

struct AppearanceTexture {
  Image image;      // linear RGB, straight alpha; width = slices * slice width
  int slices = 1;
  int stripes = 16;
  int slice_width() const { return image.width / slices; }
};

// A saturated colour per stripe, linear RGB: hues around the wheel with a stride
// that puts neighbouring stripes far apart.
Rgb stripe_color(int stripe, int stripes);

// The built-in looks of fig 3.18:
//   lic         (a) 2D LIC of white noise along a straight flow, grey
//   streamtube  (b) illuminated tubes in saturated colours, one hue per stripe
//   strokes     (c) line-bundle strokes whose tails fade to transparent
//   cones       (d) a 3D texture of solid cones pointing downstream
// `size` is the slice's width and height in texels (cones use size / 2 across).
AppearanceTexture builtin_appearance(const std::string& name, int stripes, int size = 256, std::uint64_t seed = 7);
bool is_builtin_appearance(const std::string& name);
// The slices of a look's texture: the built-in's (16 for cones, else 1), or what
// the scene gives for an image file.
int appearance_slices(const std::string& name, int image_slices);

// floor(x), exactly, without SSE4.1's rounding instruction (the baseline x86-64
// build has none and expands std::floor into a longer sequence). The sign of a
// zero result may differ, which no caller below can see.
inline double floor_exact(double x) {
  if (!(std::fabs(x) < 2147483647.0)) return std::floor(x);  // large, Inf or NaN
  const double t = double(int(x));  // truncation towards zero
  return t > x ? t - 1.0 : t;
}

// Straight-alpha RGBA (linear) at tuple (u, v, w): bilinear within the slice
// (clamped at its sides), repeating along v, nearest slice in w. `linear` is the
// texture's image decoded to linear RGB. The reference calls it at every visible
// voxel of a trace volume, so the layout's sizes are worked out once.
// Four floats as one vector (GCC's and Clang's vector extension): RGBA texels
// blended channel by channel in one instruction each.
typedef float Rgba4 __attribute__((vector_size(16)));
inline Rgba4 load4(const float* p) {
  Rgba4 v;
  std::memcpy(&v, p, sizeof v);
  return v;
}

class AppearanceSampler {
 public:
  AppearanceSampler() = default;
  AppearanceSampler(const Image& linear, int slices)
      : texels_(linear.rgba.data()), width_(linear.width), slices_(slices), slice_width_(linear.width / slices),
        height_(linear.height) {}

  // The four texels around (u, v, w) and the weights between them.
  struct Footprint {
    const float *p00, *p10, *p01, *p11;
    double fx, fy;
    // Channel k (0-2 RGB, 3 alpha), blended.
    double operator[](int k) const {
      return (1 - fy) * ((1 - fx) * p00[k] + fx * p10[k]) + fy * ((1 - fx) * p01[k] + fx * p11[k]);
    }
  };

  Footprint footprint(double u, double v, double w) const {
    const int sw = slice_width_, h = height_;
    const int slice = std::clamp(int(floor_exact(w * slices_)), 0, slices_ - 1);
    // Texel centres at (i + 1/2) / size; v up from the bottom row.
    const double x = std::clamp(u * sw - 0.5, 0.0, double(sw - 1));
    double y = (1.0 - (v - floor_exact(v))) * h - 0.5;
    const int x0 = std::min(int(x), sw - 1), x1 = std::min(x0 + 1, sw - 1);
    const int yf = int(floor_exact(y));
    // v - floor(v) in [0, 1) puts y in [-1/2, h - 1/2): yf in [-1, h - 1] wraps by one
    // addition (what a modulo gives, without two integer divisions per sample).
    const int y0 = yf < 0 ? yf + h : (yf >= h ? yf - h : yf), y1 = y0 + 1 == h ? 0 : y0 + 1;
    return {texel(slice * sw + x0, y0), texel(slice * sw + x1, y0), texel(slice * sw + x0, y1),
            texel(slice * sw + x1, y1), x - x0, y - yf};
  }

  // footprint() for N tuples at once, in single precision and without branches so
  // that the compiler vectorizes it (the reference finds every voxel's footprint
  // when it loads a trace volume: 17 M of them for 256^3). Tuples must be finite.
  template <int N>
  struct Footprints {
    int t00[N], t10[N], t01[N], t11[N];  // the four texels, as pixel indices y * width + x
    float w00[N], w10[N], w01[N], w11[N];  // their bilinear weights
  };
  // (std::clamp returns a reference, which keeps GCC from making the loop's
  // selects branch-free.)
  static float clamp_value(float x, float lo, float hi) {
    x = x < lo ? lo : x;
    return x > hi ? hi : x;
  }
  template <int N>
  void footprints(const float* u, const float* v, const float* w, float v_shift, Footprints<N>& out) const {
    const float sw = float(slice_width_), h = float(height_), slices = float(slices_);
    const int width = width_, last_x = slice_width_ - 1, rows = height_;
    for (int o = 0; o < N; ++o) {
      // Truncation is floor for the clamped, non-negative positions; beyond 2^23 a
      // float is an integer, so v's fraction is 0 there as it is.
      const int slice = int(clamp_value(w[o] * slices, 0.0f, slices - 1));
      const float x = clamp_value(u[o] * sw - 0.5f, 0.0f, sw - 1);
      const int x0 = int(x), x1 = x0 + int(x0 < last_x);
      const float vc = clamp_value(v[o] + v_shift, -8388608.0f, 8388608.0f);
      const float t = float(int(vc)), fraction = vc - (t - float(t > vc));
      const float y = (1 - fraction) * h - 0.5f;  // in (-1/2, h - 1/2]
      const int yf = int(y + 1) - 1, y0 = yf + rows * int(yf < 0), y1 = (y0 + 1) * int(y0 + 1 != rows);
      const int base = slice * slice_width_;
      out.t00[o] = y0 * width + base + x0, out.t10[o] = y0 * width + base + x1;
      out.t01[o] = y1 * width + base + x0, out.t11[o] = y1 * width + base + x1;
      // The weights here, where the loop goes four voxels at a time.
      const float fx = x - float(x0), fy = y - float(yf);
      out.w00[o] = (1 - fx) * (1 - fy), out.w10[o] = fx * (1 - fy), out.w01[o] = (1 - fx) * fy, out.w11[o] = fx * fy;
    }
  }
  // Footprint o of a batch, blended: RGBA.
  template <int N>
  std::array<float, 4> blend(const Footprints<N>& f, int o) const {
    const float *p00 = texels_ + 4 * std::size_t(f.t00[o]), *p10 = texels_ + 4 * std::size_t(f.t10[o]);
    const float *p01 = texels_ + 4 * std::size_t(f.t01[o]), *p11 = texels_ + 4 * std::size_t(f.t11[o]);
    // The four channels in one vector (each channel's sum in the scalar order).
    const Rgba4 sum = f.w00[o] * load4(p00) + f.w10[o] * load4(p10) + f.w01[o] * load4(p01) + f.w11[o] * load4(p11);
    std::array<float, 4> rgba;
    std::memcpy(rgba.data(), &sum, sizeof rgba);
    return rgba;
  }
  // Fetches footprint o's two texel rows ahead of blend().
  template <int N>
  void prefetch(const Footprints<N>& f, int o) const {
    __builtin_prefetch(texels_ + 4 * std::size_t(f.t00[o]));
    __builtin_prefetch(texels_ + 4 * std::size_t(f.t01[o]));
  }

  std::array<double, 4> operator()(double u, double v, double w) const {
    const Footprint f = footprint(u, v, w);
    return {f[0], f[1], f[2], f[3]};
  }

 private:
  const float* texel(int x, int y) const { return texels_ + 4 * (std::size_t(y) * std::size_t(width_) + std::size_t(x)); }
  const float* texels_ = nullptr;  // the image's, which must outlive the sampler
  int width_ = 0, slices_ = 1, slice_width_ = 0, height_ = 0;
};

inline std::array<double, 4> sample_appearance(const Image& linear, int slices, double u, double v, double w) {
  return AppearanceSampler(linear, slices)(u, v, w);
}

}  // namespace flowscene

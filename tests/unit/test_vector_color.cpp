// Seed 002's vector-to-colour mapping: known directions give known colours.
#include "shape/vector_color.h"

#include <gtest/gtest.h>

#include <cmath>
#include <numbers>

namespace flowscene {
namespace {

void expect_rgb(Rgb got, Rgb want, const char* what) {
  for (int k = 0; k < 3; ++k) EXPECT_NEAR(got[k], want[k], 1e-12) << what << " channel " << k;
}

TEST(VectorColor, HlsPrimariesAndGrey) {
  expect_rgb(hls_to_rgb(0, 0.5, 1), {1, 0, 0}, "red");
  expect_rgb(hls_to_rgb(120, 0.5, 1), {0, 1, 0}, "green");
  expect_rgb(hls_to_rgb(240, 0.5, 1), {0, 0, 1}, "blue");
  expect_rgb(hls_to_rgb(60, 0.5, 1), {1, 1, 0}, "yellow");
  expect_rgb(hls_to_rgb(300, 0.25, 0), {0.25, 0.25, 0.25}, "no saturation is grey");
  expect_rgb(hls_to_rgb(0, 0.5, 0.5), {0.75, 0.25, 0.25}, "half-saturated red");
}

TEST(VectorColor, KnownVectorsMapToKnownColours) {
  // Axis x (the free stream); hue 0 towards the world axis least aligned with it (y).
  const HlsMapping m = HlsMapping::about({2, 0, 0});
  EXPECT_NEAR(m.axis.x, 1, 1e-15);
  // Along the axis: saturation 0, grey at lightness 0.5, whatever the length.
  expect_rgb(vector_hls_srgb({3, 0, 0}, m), {0.5, 0.5, 0.5}, "along the axis");
  // Against the axis: angle 180 degrees, full saturation.
  const Rgb against = vector_hls_srgb({-1, 0, 0}, m);
  EXPECT_NEAR(std::max({against[0], against[1], against[2]}) - std::min({against[0], against[1], against[2]}), 1.0,
              1e-12);
  // Across the axis towards +y: hue 0, half saturation (seed 002: vectors
  // perpendicular to the free stream sit at 50%).
  expect_rgb(vector_hls_srgb({0, 5, 0}, m), {0.75, 0.25, 0.25}, "across, towards the reference");
  // A third of a turn on from +y about x (towards +z = x cross y): hue 120, then 240.
  const double a = 2 * std::numbers::pi / 3;
  expect_rgb(vector_hls_srgb({0, std::cos(a), std::sin(a)}, m), {0.25, 0.75, 0.25}, "hue 120");
  expect_rgb(vector_hls_srgb({0, std::cos(2 * a), std::sin(2 * a)}, m), {0.25, 0.25, 0.75}, "hue 240");
  // 45 degrees off the axis: saturation 1/4.
  expect_rgb(vector_hls_srgb({1, 1, 0}, m), hls_to_rgb(0, 0.5, 0.25), "45 degrees");
  // Zero maps to grey rather than NaN.
  expect_rgb(vector_hls_srgb({0, 0, 0}, m), {0.5, 0.5, 0.5}, "zero vector");
}

TEST(VectorColor, LegendCentreIsGreyAndRimSaturated) {
  const HlsMapping m = HlsMapping::about({0, 0, 1});
  TransferTable ramp;  // opacity 0 -> 1
  Image legend = hls_legend(m, ramp, 128);
  const float* centre = legend.pixel(64, 64);
  EXPECT_NEAR(centre[0], centre[1], 0.02);
  EXPECT_NEAR(centre[1], centre[2], 0.02);
  const float* rim = legend.pixel(125, 64);  // hue 0 at the rim: red
  EXPECT_GT(rim[0], 0.9f);
  EXPECT_LT(rim[1], 0.05f);
  // The bar: opaque (dark) at the top, clear (white) at the bottom.
  EXPECT_LT(legend.pixel(128 + 8 + 10, 1)[0], 0.05f);
  EXPECT_GT(legend.pixel(128 + 8 + 10, 126)[0], 0.95f);
}

}  // namespace
}  // namespace flowscene

// Vectors to colours (seed 002, "vector field volume rendering"): spherical
// coordinates about an axis (the free stream), magnitude to opacity, azimuth
// about the axis to hue, the angle to the axis to saturation, through HLS.
//
// The angle to the axis maps to saturation linearly over [0, 180] degrees:
// along the axis is grey, across it half saturated, against it fully saturated
// (seed 002 notes that vorticity, nearly perpendicular to the flow, sits near
// 50% saturation under this mapping). Hue 0 (red) is the azimuth of `reference`.
#pragma once

#include "render/image.h"
#include "scene/manifest.h"

namespace flowscene {

struct HlsMapping {
  Vec3 axis{1, 0, 0};       // the free stream; normalized by the constructor helper
  Vec3 reference{0, 0, 1};  // hue 0: projected onto the plane across the axis
  double lightness = 0.5;   // HLS lightness; 0.5 gives the purest hues

  // A mapping about `axis` (nonzero) with hue 0 towards the world axis least
  // aligned with it.
  static HlsMapping about(Vec3 axis);
};

// HLS (Foley & van Dam) to RGB, all in [0, 1]; hue in degrees.
Rgb hls_to_rgb(double hue_deg, double lightness, double saturation);

// The colour of direction v (any length > 0; zero maps to grey), sRGB-encoded
// as HLS is, and linear RGB for rendering.
Rgb vector_hls_srgb(Vec3 v, const HlsMapping& m);
Rgb vector_hls_linear(Vec3 v, const HlsMapping& m);

// The legend seed 002 asks for: a disc of hues about the axis seen end on (angle =
// azimuth, radius = angle to the axis, 0 at the centre to 180 degrees at the rim)
// beside a bar of opacity against magnitude; `opacity` maps t in [0, 1] (the
// magnitude over the volume's range) to opacity. Linear RGBA, white background.
Image hls_legend(const HlsMapping& m, const TransferTable& opacity, int size = 256);

}  // namespace flowscene

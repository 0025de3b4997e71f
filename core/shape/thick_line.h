// Thick lines (seed 003, sec. 3.3.3-3.3.4): a streamline widened into a bundle of
// satellite strips, each carrying the trace tuple that the appearance texture is
// looked up with.
//
// A mask, a disc of radius R sampled finer than one voxel, is swept along the
// medial streamline perpendicular to its tangent (fig 3.11). The mask turns with
// rotation-minimizing frames (double reflection, Wang, Juttler, Zheng & Liu,
// "Computation of rotation minimizing frames", ACM TOG 27(1), 2008), so it never
// flips at an inflection as Frenet frames do. Mask point (a, b) (in the frame's
// U, V axes) traces one satellite strip. Every strip vertex carries:
//  - trace_id, trace_id2: the streamline identifier Sid = H(...) (eq 3.3) as the
//    stripe of the appearance texture, and the point's place across the line inside
//    it, so neighbouring strips map to neighbouring texture positions (fig 3.7);
//  - trace_param: the medial line's arc length, segmented and wrapped to [0, 1)
//    per segment length L (sec. 3.3.3, fig 3.8);
//  - alpha = ar(distance to the medial line) * al(arc length) (fig 3.12);
//  - normal: the vertex minus the mask centre (sec. 3.5), or the illuminated-
//    streamline normal in the L-T plane.
#pragma once

#include "trace/curve_set.h"
#include "util/floor_int.h"
#include "util/vec3.h"

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdint>
#include <string>
#include <vector>

namespace flowscene {

// How a streamline picks its stripe of the appearance texture (eq 3.3).
enum class StripeHash {
  random,         // from the curve's index and rng_seed
  index,          // the curve's index modulo the stripes: distinct stripes for up to `stripes` lines
  seed_position,  // from the seed's coordinates: the same line keeps its stripe when others change
  speed,          // the speed at the seed, low to high across the stripes (a physical quantity)
};
StripeHash parse_stripe_hash(const std::string& name);  // random, index, seed_position, speed; throws UsageError

enum class NormalMode {
  mask,           // vertex minus mask centre (sec. 3.5)
  light_tangent,  // in the plane of the light vector L and tangent T (illuminated streamlines)
};

struct ThickLineParams {
  double radius = 0.01;          // R, world units
  double mask_spacing = 0;       // satellite strip spacing, world units; 0: R / 3
  double segment_length = 0.1;   // L: trace_param wraps to [0, 1) every L of arc length, world units
  double edge = 0;               // t of fig 3.12: ar falls linearly from 1 at (1 - t) R to 0 at R
  double end_fade = 0;           // d of fig 3.12: al rises from 0 to 1 over d at each end, world units
  int stripes = 16;              // stripes of the appearance texture across u
  double stripe_fill = 0.9;      // fraction of its stripe a line spans across (gaps keep stripes apart)
  StripeHash hash = StripeHash::random;
  std::uint64_t rng_seed = 1;
  NormalMode normal = NormalMode::mask;
  Vec3 light{0, 0, 1};           // towards the light, for NormalMode::light_tangent
};

// A rotation-minimizing frame per vertex of one curve: tangent T, and U, V
// spanning the plane perpendicular to it.
struct CurveFrames {
  std::vector<Vec3> tangent, u, v;
};
CurveFrames rotation_minimizing_frames(const CurveSet& curves, std::size_t curve);

// ar of fig 3.12: 1 up to (1 - edge) R, then linearly to 0 at R (r in world units).
inline double radial_alpha(double r, double radius, double edge) {
  if (r >= radius) return 0.0;
  const double inner = (1.0 - edge) * radius;
  if (r <= inner || edge <= 0) return 1.0;
  return (radius - r) / (radius - inner);
}
// al of fig 3.12: a linear ramp over end_fade at each end (l from the start, of
// total length `total`); 1 when end_fade is 0.
inline double along_alpha(double l, double total, double end_fade) {
  if (end_fade <= 0) return 1.0;
  return std::clamp(std::min(l, total - l) / end_fade, 0.0, 1.0);
}

// The illuminated-streamline normal (Zockler, Stalling & Hege 1996): the unit
// vector of the L-T plane perpendicular to the unit tangent t, towards the unit
// light vector; `fallback` when L is along t.
inline Vec3 light_tangent_normal(Vec3 light, Vec3 t, Vec3 fallback) {
  const Vec3 n = light - t * dot(light, t);
  return length(n) > 1e-9 ? normalize(n) : fallback;
}

// The stripe of each curve, in [0, stripes).
std::vector<int> curve_stripes(const CurveSet& curves, const ThickLineParams& p);

// The trace identifiers of a point (a, b) across a line (fractions of R, within
// the unit disc) in stripe `stripe`: u within the stripe, w across it (3D tuples).
inline double trace_id_of(int stripe, double a, const ThickLineParams& p) {
  return (stripe + 0.5 + 0.5 * p.stripe_fill * a) / p.stripes;
}
inline double trace_id2_of(double b) { return 0.5 + 0.5 * b; }
// trace_param of arc length s (world units from the line's start). (Inline, with
// floor_int: the voxelizer calls it for every voxel.)
inline double trace_param_of(double s, double segment_length) {
  const double w = s / segment_length;
  // (copysign: floor(-0.0) is -0.0, and w - floor(w) then +0.0, as before)
  const double whole =
      std::fabs(w) < 4503599627370496.0 ? std::copysign(double(floor_int<long long>(w)), w) : std::floor(w);  // 2^52
  const double f = w - whole;
  return f < 1.0 ? f : 0.0;
}

// The satellite strips of every curve, as one CurveSet with the trace tuple per
// vertex. Strip k of a line uses mask point mask[k]; `medial[c]` is strip c's line.
struct ThickLineBundle {
  CurveSet strips;                 // positions, arc_length (the medial line's), speed
  std::vector<float> trace_id, trace_id2, trace_param, alpha;  // per vertex
  std::vector<Vec3> normal;        // per vertex, unit length
  std::vector<std::uint32_t> medial;  // per strip: its medial curve
  std::vector<std::array<double, 2>> mask;  // (a, b) of each mask point, world units
};

// The mask: a square lattice of spacing mask_spacing clipped to the disc of radius R,
// ordered by rows (b, then a), so adjacent indices are adjacent strips.
std::vector<std::array<double, 2>> disc_mask(const ThickLineParams& p);

ThickLineBundle make_thick_line_bundle(const CurveSet& medial, const ThickLineParams& p);

}  // namespace flowscene

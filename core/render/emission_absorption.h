// One step of emission-absorption volume rendering, the model every renderer of a
// manifest volume follows (docs/manifest.md): over a path of length dt the medium
// is homogeneous, with absorption coefficient sa = absorption * A(t) and emitted
// radiance emission * E(t) * tint per unit length, so the step integrates exactly:
//   L += T * e * (1 - exp(-sa dt)) / sa,   T *= exp(-sa dt)   (L += T * e * dt when sa = 0).
#pragma once

#include "scene/manifest.h"

#include <algorithm>
#include <array>
#include <cmath>
#include <vector>

namespace flowscene {

// The step for absorption coefficient sa and emitted radiance e per unit length.
inline void emit_and_absorb(double sa, const Rgb& e, double dt, double& transmittance, Rgb& radiance) {
  const double step_transmittance = std::exp(-sa * dt);
  const double weight = sa > 0 ? (1.0 - step_transmittance) / sa : dt;
  for (int k = 0; k < 3; ++k) radiance[k] += transmittance * e[k] * weight;
  transmittance *= step_transmittance;
}

// A manifest volume's step at opacity A(t) and emission E(t).
inline void emit_and_absorb(const VolumeDesc& d, double opacity, const Rgb& emitted, double dt, double& transmittance,
                            Rgb& radiance) {
  const Rgb e{d.emission * emitted[0] * d.emission_color[0], d.emission * emitted[1] * d.emission_color[1],
              d.emission * emitted[2] * d.emission_color[2]};
  emit_and_absorb(d.absorption * opacity, e, dt, transmittance, radiance);
}

// A vector volume's step: emission A(t) times the voxel's colour c (anything
// indexed [0..2]). A colour with a NaN or infinite entry (a hole in another tool's
// grid) and a step that neither emits nor absorbs leave everything as it is.
template <typename Colour>
void emit_and_absorb_coloured(const VolumeDesc& d, double opacity, const Colour& c, double dt, double& transmittance,
                              Rgb& radiance) {
  if (!(std::isfinite(c[0]) && std::isfinite(c[1]) && std::isfinite(c[2]))) return;
  const Rgb emitted{opacity * c[0], opacity * c[1], opacity * c[2]};
  if (opacity <= 0 && emitted[0] <= 0 && emitted[1] <= 0 && emitted[2] <= 0) return;
  emit_and_absorb(d, opacity, emitted, dt, transmittance, radiance);
}

// A volume's full step tabulated over t: the step's transmittance exp(-sa dt) and
// the radiance it adds, e (1 - exp(-sa dt)) / sa, at n + 1 even t in [0, 1],
// interpolated linearly. Exact where A(t) and E(t) are (piecewise) linear within a
// table cell except for the exponential's curvature, which at n = 4096 changes
// no 8-bit value; it replaces an exp and the transfer-table search per sample.
struct StepTable {
  static constexpr int n = 4096;
  std::vector<float> transmittance;           // n + 1
  std::vector<std::array<float, 3>> added;    // n + 1: per unit incoming transmittance

  StepTable(const VolumeDesc& d, double dt) : transmittance(n + 1), added(n + 1) {
    for (int i = 0; i <= n; ++i) {
      double a;
      Rgb e;
      d.transfer.evaluate(double(i) / n, a, e);
      double T = 1.0;
      Rgb L{0, 0, 0};
      emit_and_absorb(d, a, e, dt, T, L);
      transmittance[std::size_t(i)] = float(T);
      added[std::size_t(i)] = {float(L[0]), float(L[1]), float(L[2])};
    }
  }
  // The step at t in [0, 1]: radiance += T * added(t), T *= transmittance(t).
  void step(double t, double& T, Rgb& radiance) const {
    const double x = clamp_unit(t) * n;
    const int i = std::min(int(x), n - 1);
    const double f = x - i;
    const std::size_t a = std::size_t(i), b = a + 1;
    for (int k = 0; k < 3; ++k)
      radiance[k] += T * (added[a][std::size_t(k)] + f * (added[b][std::size_t(k)] - added[a][std::size_t(k)]));
    T *= transmittance[a] + f * (transmittance[b] - transmittance[a]);
  }
};

// A step of fixed length dt through a medium of opacity a in [0, 1] scaled by
// `absorption`: emit_and_absorb's transmittance exp(-absorption a dt) and
// radiance weight (1 - exp(-absorption a dt)) / (absorption a), tabulated at
// n + 1 even a and interpolated linearly: one exp per table entry instead of one
// per sample. For the trace volumes, whose sample colour comes from a texture
// and not from a transfer table (StepTable).
struct OpacityStepTable {
  static constexpr int n = 4096;
  double dt = 0;
  std::vector<double> transmittance, weight;  // n + 1 each

  OpacityStepTable(double absorption, double dt_) : dt(dt_), transmittance(n + 1), weight(n + 1) {
    for (int i = 0; i <= n; ++i) {
      double T = 1.0;
      Rgb L{0, 0, 0};
      emit_and_absorb(absorption * double(i) / n, Rgb{1, 1, 1}, dt, T, L);
      transmittance[std::size_t(i)] = T;
      weight[std::size_t(i)] = L[0];
    }
  }
  // The step at opacity a (clamped to [0, 1]) emitting `emitted` times `colour`
  // per unit length (the two apart: one product scales the colour's three).
  void step(double a, double emitted, const Rgb& colour, double& T, Rgb& radiance) const {
    const double x = clamp_unit(a) * n;
    const int i = std::min(int(x), n - 1);
    const double f = x - i;
    const std::size_t lo = std::size_t(i), hi = lo + 1;
    const double w = weight[lo] + f * (weight[hi] - weight[lo]);
    const double g = T * w * emitted;
    for (int k = 0; k < 3; ++k) radiance[k] += g * colour[k];
    T *= transmittance[lo] + f * (transmittance[hi] - transmittance[lo]);
  }
};

}  // namespace flowscene

// One step of emission-absorption volume rendering, the model every renderer of a
// manifest volume follows (docs/manifest.md): over a path of length dt the medium
// is homogeneous, with absorption coefficient sa = absorption * A(t) and emitted
// radiance emission * E(t) * tint per unit length, so the step integrates exactly:
//   L += T * e * (1 - exp(-sa dt)) / sa,   T *= exp(-sa dt)   (L += T * e * dt when sa = 0).
#pragma once

#include "scene/manifest.h"

#include <cmath>

namespace flowscene {

inline void emit_and_absorb(const VolumeDesc& d, double opacity, const Rgb& emitted, double dt, double& transmittance,
                            Rgb& radiance) {
  const double sa = d.absorption * opacity;
  const double step_transmittance = std::exp(-sa * dt);
  const double weight = sa > 0 ? (1.0 - step_transmittance) / sa : dt;
  for (int k = 0; k < 3; ++k) radiance[k] += transmittance * d.emission * emitted[k] * d.emission_color[k] * weight;
  transmittance *= step_transmittance;
}

}  // namespace flowscene

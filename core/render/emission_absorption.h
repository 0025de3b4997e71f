// One step of emission-absorption volume rendering, the model every renderer of a
// manifest volume follows (docs/manifest.md): over a path of length dt the medium
// is homogeneous, with absorption coefficient sa = absorption * A(t) and emitted
// radiance emission * E(t) * tint per unit length, so the step integrates exactly:
//   L += T * e * (1 - exp(-sa dt)) / sa,   T *= exp(-sa dt)   (L += T * e * dt when sa = 0).
#pragma once

#include "scene/manifest.h"

#include <cmath>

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

}  // namespace flowscene

// The reference's isosurface mode (seed 000, "the first point at which the
// function vanishes"): each ray is marched through the scalar grid at a fixed step
// in voxels; the first step whose two ends lie on opposite sides of the level is
// refined by bisection, and the normal is the gradient of the trilinear
// interpolant by central differences one voxel apart, so it varies smoothly across
// cells. 8^3 blocks whose values all lie below the level are crossed in one jump
// (seed 000's early rejection of empty regions).
#pragma once

#include "render/dense_volume.h"
#include "scene/manifest.h"

#include <filesystem>
#include <optional>

namespace flowscene {

class IsosurfaceMarcher {
 public:
  // Loads the grid; throws InputError naming the file and grid.
  IsosurfaceMarcher(const std::filesystem::path& manifest_dir, const IsosurfaceDesc& desc);

  struct Hit {
    double t = 0;
    Vec3 normal;  // unit, pointing out of the inside (towards lower values)
  };
  // The first crossing along o + t d for t in (t_min, t_max), d a unit vector;
  // step_voxels > 0 overrides the manifest's step.
  std::optional<Hit> first_hit(Point3 o, Vec3 d, double t_min, double t_max, double step_voxels = 0) const;

  // The grid's value minus the level at a world point (trilinear).
  double level_offset(Point3 p) const;
  const IsosurfaceDesc& desc() const { return desc_; }

  static constexpr int bisection_steps = 20;  // the step shrinks 2^20-fold: far below a pixel

 private:
  double f(double x, double y, double z) const { return dense_.sample(x, y, z) - desc_.level; }
  Vec3 gradient(double x, double y, double z) const;
  IsosurfaceDesc desc_;
  DenseVolume dense_;  // block flags: can the block's values reach the level?
  Bounds3 box_;
};

}  // namespace flowscene

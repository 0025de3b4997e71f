// The reference's isosurface mode (seed 000, "the first point at which the
// function vanishes"), exact for the trilinear interpolant: each ray walks the
// cells it crosses; in a cell whose corners straddle the level, the interpolant
// along the ray is a cubic (Marmitt et al. 2004), split at its turning points into
// monotonic pieces, and the first piece that changes side is refined by bisection.
// No step can skip a thin fold or a grazing crossing. The normal is the gradient of
// the trilinear interpolant by central differences one voxel apart, so it varies
// smoothly across cells. Cells of 8^3 blocks whose values all lie below the level
// are passed without reading them (seed 000's early rejection of empty regions).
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
  // The first crossing along o + t d for t in (t_min, t_max), d a unit vector:
  // exact, with no ray-march step.
  std::optional<Hit> first_hit(Point3 o, Vec3 d, double t_min, double t_max) const;

  // The grid's value minus the level at a world point (trilinear).
  double level_offset(Point3 p) const;
  const IsosurfaceDesc& desc() const { return desc_; }

  static constexpr int bisection_steps = 48;  // at most: bisection stops at 1e-12 of the cell's crossing

 private:
  double f(double x, double y, double z) const { return dense_.sample(x, y, z) - desc_.level; }
  Vec3 gradient(double x, double y, double z) const;
  IsosurfaceDesc desc_;
  DenseVolume dense_;  // block flags: can the block's values reach the level?
  Bounds3 box_;
};

}  // namespace flowscene

#include "render/isosurface_render.h"

#include "io/vdb_file.h"
#include "util/errors.h"

#include <openvdb/io/File.h>
#include <tbb/parallel_for.h>

#include <cmath>

namespace flowscene {

IsosurfaceMarcher::IsosurfaceMarcher(const std::filesystem::path& manifest_dir, const IsosurfaceDesc& desc)
    : desc_(desc) {
  openvdb::initialize();
  const std::string path = (manifest_dir / desc.file).string();
  openvdb::FloatGrid::Ptr grid;
  try {
    openvdb::io::File file(path);
    open_for_reading(file);
    grid = openvdb::gridPtrCast<openvdb::FloatGrid>(file.readGrid(desc.grid));
    file.close();
  } catch (const openvdb::Exception& e) {
    throw InputError(path, "grid '" + desc.grid + "'", e.what());
  }
  if (!grid) throw InputError(path, "grid '" + desc.grid + "'", "not a float grid");
  const openvdb::math::Transform& xf = grid->transform();
  if (xf.mapType() != openvdb::math::UniformScaleTranslateMap::mapType() &&
      xf.mapType() != openvdb::math::UniformScaleMap::mapType())
    throw InputError(path, "grid '" + desc.grid + "'", "an isosurface grid needs uniform axis-aligned voxels");
  if (!(grid->background() < desc.level))
    throw InputError(path, "grid '" + desc.grid + "'", "the background must lie below the level (it reads as outside)");
  openvdb::CoordBBox bbox = grid->evalActiveVoxelBoundingBox();
  if (bbox.empty()) throw InputError(path, "grid '" + desc.grid + "'", "no active voxels");
  bbox.expand(1);
  const openvdb::Coord dim = bbox.dim();
  if (double(dim.x()) * dim.y() * dim.z() > double(1 << 28))
    throw InputError(path, "grid '" + desc.grid + "'", "more than 2^28 voxels in its active box");
  DenseVolume& dv = dense_;
  dv.nx = dim.x(), dv.ny = dim.y(), dv.nz = dim.z();
  dv.voxel = grid->voxelSize()[0];
  dv.origin = xf.indexToWorld(bbox.min().asVec3d());
  dv.outside = grid->background();
  copy_to_dense(*grid, bbox, dv.values);
  // A block can hold the surface only if some value a sample in it reads reaches the level.
  const double level = desc_.level;
  dv.flag_blocks_where_any([level](float v) { return v >= level; });
  dv.background_shows = false;
  const openvdb::Vec3d hi = dv.origin + openvdb::Vec3d(dv.nx - 1, dv.ny - 1, dv.nz - 1) * dv.voxel;
  box_ = {{dv.origin.x(), dv.origin.y(), dv.origin.z()}, {hi.x(), hi.y(), hi.z()}};
}

double IsosurfaceMarcher::level_offset(Point3 p) const {
  return f((p.x - dense_.origin.x()) / dense_.voxel, (p.y - dense_.origin.y()) / dense_.voxel,
           (p.z - dense_.origin.z()) / dense_.voxel);
}

Vec3 IsosurfaceMarcher::gradient(double x, double y, double z) const {
  return Vec3{dense_.sample(x + 1, y, z) - dense_.sample(x - 1, y, z), dense_.sample(x, y + 1, z) - dense_.sample(x, y - 1, z),
              dense_.sample(x, y, z + 1) - dense_.sample(x, y, z - 1)} *
         (0.5 / dense_.voxel);
}

std::optional<IsosurfaceMarcher::Hit> IsosurfaceMarcher::first_hit(Point3 o, Vec3 d, double t_min, double t_max,
                                                                   double step_voxels) const {
  double t0 = t_min, t1 = t_max;
  if (!clip_ray(box_, o, d, t0, t1)) return std::nullopt;
  const double step = dense_.voxel * (step_voxels > 0 ? step_voxels : desc_.step_voxels);
  const Vec3 io{(o.x - dense_.origin.x()) / dense_.voxel, (o.y - dense_.origin.y()) / dense_.voxel,
                (o.z - dense_.origin.z()) / dense_.voxel};
  const Vec3 id = d / dense_.voxel;
  auto f_at = [&](double t) { return f(io.x + id.x * t, io.y + id.y * t, io.z + id.z * t); };

  // Samples at t0 + s step (and t1); a crossing lies between two consecutive ones
  // whose offsets differ in sign. Inside a block below the level every point is
  // outside, so skipping it keeps "outside" as the previous sample's side.
  double t_prev = t0, f_prev = f_at(t0);
  for (long long s = 1;; ++s) {
    double t = std::min(t0 + double(s) * step, t1);
    const double x = io.x + id.x * t, y = io.y + id.y * t, z = io.z + id.z * t;
    if (f_prev < 0 && !dense_.block_shows(x, y, z)) {
      const double exit = dense_.block_exit(io, id, x, y, z);
      if (exit >= t1 || !(t < t1)) return std::nullopt;
      const long long next = (long long)std::floor((exit - t0) / step);  // the last sample before the exit
      if (next > s) s = next, t = t0 + double(s) * step;
      t_prev = t, f_prev = f_at(t);  // read, not assumed: the sample may sit on the block's far face
      continue;
    }
    const double f_t = f_at(t);
    if ((f_prev < 0) != (f_t < 0)) {
      // Bisection keeps the two ends on opposite sides.
      double a = t_prev, b = t, fa = f_prev;
      for (int k = 0; k < bisection_steps; ++k) {
        const double m = 0.5 * (a + b), fm = f_at(m);
        if ((fm < 0) == (fa < 0)) a = m, fa = fm;
        else b = m;
      }
      Hit hit;
      hit.t = 0.5 * (a + b);
      const Point3 p = o + d * hit.t;
      const Vec3 g = gradient((p.x - dense_.origin.x()) / dense_.voxel, (p.y - dense_.origin.y()) / dense_.voxel,
                              (p.z - dense_.origin.z()) / dense_.voxel);
      hit.normal = length(g) > 0 ? normalize(-g) : -d;
      return hit;
    }
    if (!(t < t1)) return std::nullopt;
    t_prev = t, f_prev = f_t;
  }
}

}  // namespace flowscene

#include "render/isosurface_render.h"

#include "io/vdb_file.h"
#include "util/errors.h"

#include <tbb/parallel_for.h>

#include <algorithm>
#include <cmath>

namespace flowscene {

IsosurfaceMarcher::IsosurfaceMarcher(const std::filesystem::path& manifest_dir, const IsosurfaceDesc& desc)
    : desc_(desc) {
  openvdb::initialize();
  const std::string path = (manifest_dir / desc.file).string();
  const openvdb::FloatGrid::Ptr grid = openvdb::gridPtrCast<openvdb::FloatGrid>(read_grids_in_parallel(path, {desc.grid})[0]);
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

namespace {

// The cubic c3 t^3 + c2 t^2 + c1 t + c0 that the trilinear interpolant of a cell
// is along a line through it (Marmitt, Kleer, Wald, Friedrich & Slusallek, "Fast
// and accurate ray-voxel intersection techniques for iso-surface ray tracing",
// 2004): with cell coordinates u(t) = a + b t, each corner's weight is a product
// of three linear factors, X_0 = 1 - u_x and X_1 = u_x (likewise y and z).
struct CellCubic {
  double c3 = 0, c2 = 0, c1 = 0, c0 = 0;
  CellCubic(const double corner[8], const double a[3], const double b[3]) {
    for (int n = 0; n < 8; ++n) {
      double p[3], q[3];
      for (int axis = 0; axis < 3; ++axis) {
        const bool upper = (n >> axis) & 1;
        p[axis] = upper ? a[axis] : 1 - a[axis];
        q[axis] = upper ? b[axis] : -b[axis];
      }
      const double c = corner[n];
      c3 += c * q[0] * q[1] * q[2];
      c2 += c * (p[0] * q[1] * q[2] + q[0] * p[1] * q[2] + q[0] * q[1] * p[2]);
      c1 += c * (p[0] * p[1] * q[2] + p[0] * q[1] * p[2] + q[0] * p[1] * p[2]);
      c0 += c * p[0] * p[1] * p[2];
    }
  }
  double operator()(double t) const { return ((c3 * t + c2) * t + c1) * t + c0; }
  // The roots of the derivative in (0, len), ascending: between them the cubic is monotonic.
  int turning_points(double len, double out[2]) const {
    const double A = 3 * c3, B = 2 * c2, C = c1;
    int n = 0;
    auto keep = [&](double t) {
      if (t > 0 && t < len) out[n++] = t;
    };
    if (A == 0) {
      if (B != 0) keep(-C / B);
    } else {
      const double disc = B * B - 4 * A * C;
      if (disc >= 0) {
        // The stable pair of roots (no cancellation between -B and the root).
        const double q = -0.5 * (B + std::copysign(std::sqrt(disc), B));
        const double r1 = q / A, r2 = q != 0 ? C / q : r1;
        keep(std::min(r1, r2));
        if (r2 != r1) keep(std::max(r1, r2));
      }
    }
    return n;
  }
};

}  // namespace

std::optional<IsosurfaceMarcher::Hit> IsosurfaceMarcher::first_hit(Point3 o, Vec3 d, double t_min, double t_max) const {
  double t0 = t_min, t1 = t_max;
  if (!clip_ray(box_, o, d, t0, t1)) return std::nullopt;
  const DenseVolume& dv = dense_;
  const double io[3] = {(o.x - dv.origin.x()) / dv.voxel, (o.y - dv.origin.y()) / dv.voxel, (o.z - dv.origin.z()) / dv.voxel};
  const double id[3] = {d.x / dv.voxel, d.y / dv.voxel, d.z / dv.voxel};
  const int n[3] = {dv.nx, dv.ny, dv.nz};
  if (n[0] < 2 || n[1] < 2 || n[2] < 2) return std::nullopt;

  // Which side the ray starts on; the hit is where it first changes.
  const bool start_outside = f(io[0] + id[0] * t0, io[1] + id[1] * t0, io[2] + id[2] * t0) < 0;
  // The cells [c, c + 1]^3 the ray crosses, in order (Amanatides & Woo's walk).
  int cell[3], step[3];
  double t_next[3], t_delta[3];
  for (int a = 0; a < 3; ++a) {
    const double x = io[a] + id[a] * t0;
    int c = int(std::floor(x));
    if (id[a] < 0 && x == c) --c;  // on a face, moving down: the lower cell
    cell[a] = std::clamp(c, 0, n[a] - 2);
    step[a] = id[a] > 0 ? 1 : -1;
    t_delta[a] = id[a] != 0 ? 1.0 / std::fabs(id[a]) : 1e300;
    t_next[a] = id[a] > 0 ? (cell[a] + 1 - io[a]) / id[a] : (id[a] < 0 ? (cell[a] - io[a]) / id[a] : 1e300);
  }
  const std::size_t sy = std::size_t(n[0]), sz = std::size_t(n[0]) * std::size_t(n[1]);
  const double level = desc_.level;
  for (double ta = t0;;) {
    const double tb = std::min({t_next[0], t_next[1], t_next[2], t1});
    // A block none of whose values reaches the level keeps the ray outside.
    const bool may_cross =
        !start_outside || dv.shows[std::size_t(cell[0] / DenseVolume::block) +
                                   std::size_t(dv.bx) * (std::size_t(cell[1] / DenseVolume::block) +
                                                         std::size_t(dv.by) * std::size_t(cell[2] / DenseVolume::block))];
    if (may_cross && tb > ta) {
      const float* p = &dv.values[std::size_t(cell[0]) + sy * std::size_t(cell[1]) + sz * std::size_t(cell[2])];
      double corner[8];
      bool any_outside = false, any_inside = false;
      for (int m = 0; m < 8; ++m) {
        corner[m] = double(p[(m & 1) + ((m >> 1) & 1) * sy + ((m >> 2) & 1) * sz]) - level;
        (corner[m] < 0 ? any_outside : any_inside) = true;
      }
      // The interpolant lies between its corners: a cell wholly on the ray's side has no crossing.
      if (start_outside ? any_inside : any_outside) {
        double a[3], b[3];
        for (int k = 0; k < 3; ++k) a[k] = io[k] + id[k] * ta - cell[k], b[k] = id[k];
        const CellCubic g(corner, a, b);
        const double len = tb - ta;
        double cuts[4] = {0, 0, 0, 0};
        const int turns = g.turning_points(len, cuts + 1);
        cuts[turns + 1] = len;
        for (int k = 0; k <= turns; ++k) {
          double lo = cuts[k], hi = cuts[k + 1];
          if ((g(hi) < 0) == start_outside) continue;  // monotonic between cuts: no change in [lo, hi]
          // The first change lies in (lo, hi]: bisect, lo on the start's side.
          for (int it = 0; it < bisection_steps && hi - lo > 1e-12 * len; ++it) {
            const double mid = 0.5 * (lo + hi);
            ((g(mid) < 0) == start_outside ? lo : hi) = mid;
          }
          Hit hit;
          hit.t = ta + 0.5 * (lo + hi);
          const Point3 q = o + d * hit.t;
          const Vec3 grad = gradient((q.x - dv.origin.x()) / dv.voxel, (q.y - dv.origin.y()) / dv.voxel,
                                     (q.z - dv.origin.z()) / dv.voxel);
          hit.normal = length(grad) > 0 ? normalize(-grad) : -d;
          return hit;
        }
      }
    }
    if (!(tb < t1)) return std::nullopt;
    // On to the neighbouring cell across the nearest face.
    int axis = 0;
    for (int k = 1; k < 3; ++k)
      if (t_next[k] < t_next[axis]) axis = k;
    cell[axis] += step[axis];
    if (cell[axis] < 0 || cell[axis] > n[axis] - 2) return std::nullopt;
    t_next[axis] += t_delta[axis];
    ta = tb;
  }
}

}  // namespace flowscene

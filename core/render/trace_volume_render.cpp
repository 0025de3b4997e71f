#include "render/trace_volume_render.h"

#include "io/vdb_file.h"
#include "render/emission_absorption.h"
#include "shape/appearance_texture.h"
#include "shape/colormap.h"
#include "util/errors.h"

#include <tbb/parallel_for.h>

#include <algorithm>
#include <cmath>
#include <limits>
#include <optional>
#include <type_traits>

namespace flowscene {

// appearance_ points into texture_: a copy would read the original's pixels.
static_assert(!std::is_copy_constructible_v<TraceVolumeMarcher>);

TraceVolumeMarcher::TraceVolumeMarcher(const std::filesystem::path& dir, const TraceVolumeDesc& desc)
    : desc_(desc), full_step_(desc.absorption, 0.0) {
  const std::string path = (dir / desc.file).string();
  const std::vector<std::string> names = {desc.alpha, desc.trace_id, desc.trace_param, desc.trace_id2, desc.speed, desc.normal};
  const std::vector<openvdb::GridBase::Ptr> grids = read_grids_in_parallel(path, names);
  auto float_grid = [&](std::size_t i) {
    if (names[i].empty()) return openvdb::FloatGrid::Ptr();
    auto g = openvdb::gridPtrCast<openvdb::FloatGrid>(grids[i]);
    if (!g) throw InputError(path, "grid '" + names[i] + "'", "not a float grid");
    return g;
  };
  const auto alpha = float_grid(0), id = float_grid(1), param = float_grid(2), id2 = float_grid(3), speed = float_grid(4);
  if (!alpha || !id || !param) throw InputError(path, "trace volume '" + desc.name + "'", "needs its alpha, trace_id and trace_param grids");
  openvdb::Vec3SGrid::Ptr normal;
  if (!desc.normal.empty()) {
    normal = openvdb::gridPtrCast<openvdb::Vec3SGrid>(grids[5]);
    if (!normal) throw InputError(path, "grid '" + desc.normal + "'", "not a Vec3 float grid");
  }
  if (alpha->transform().mapType() != openvdb::math::UniformScaleTranslateMap::mapType() &&
      alpha->transform().mapType() != openvdb::math::ScaleTranslateMap::mapType())
    throw InputError(path, "grid '" + desc.alpha + "'", "a trace volume needs axis-aligned uniform voxels");

  openvdb::CoordBBox bbox = id->evalActiveVoxelBoundingBox();  // the lines and their shell
  if (bbox.empty()) bbox = openvdb::CoordBBox(openvdb::Coord(0), openvdb::Coord(0));
  bbox.expand(1);
  const openvdb::Coord dim = bbox.dim();
  if (double(dim.x()) * dim.y() * dim.z() > double(1 << 28))
    throw InputError(path, "grid '" + desc.alpha + "'", "more than 2^28 voxels in its active box");
  DenseVolume& dv = alpha_;
  dv.nx = dim.x(), dv.ny = dim.y(), dv.nz = dim.z();
  dv.voxel = alpha->voxelSize()[0];
  dv.origin = alpha->indexToWorld(bbox.min().asVec3d());
  copy_to_dense(*alpha, bbox, dv.values);
  box_min_ = bbox.min();
  id_ = LeafTable<openvdb::FloatGrid>(id, bbox), param_ = LeafTable<openvdb::FloatGrid>(param, bbox);
  if (id2) id2_ = LeafTable<openvdb::FloatGrid>(id2, bbox);
  if (speed) speed_ = LeafTable<openvdb::FloatGrid>(speed, bbox);
  if (normal) normal_ = LeafTable<openvdb::Vec3SGrid>(normal, bbox);
  // A block shows when any voxel its samples read has coverage.
  dv.flag_blocks_where_any([](float v) { return v > 0; });
  const openvdb::Vec3d lo = alpha->indexToWorld(bbox.min().asVec3d()), hi = alpha->indexToWorld(bbox.max().asVec3d());
  box_ = {{lo.x(), lo.y(), lo.z()}, {hi.x(), hi.y(), hi.z()}};
  full_step_ = OpacityStepTable(desc.absorption, dv.voxel * desc.step_voxels);

  texture_ = read_image(dir / desc.appearance);
  if (texture_.width % desc.slices != 0)
    throw InputError((dir / desc.appearance).string(), "", "width is not a multiple of " + std::to_string(desc.slices) + " slices");
  decode_srgb(texture_);
  appearance_ = AppearanceSampler(texture_, desc.slices);
}

TraceVolumeMarcher::VoxelLook TraceVolumeMarcher::look_at(const LeafIndex& n, Vec3 eye, bool colour_too) const {
  const TraceVolumeDesc& d = desc_;
  const double u = id_[n], v = param_[n] + d.param_shift, w = id2_.empty() ? 0.5 : id2_[n];
  VoxelLook look;
  // A tuple with a NaN or infinite entry (a grid from elsewhere) shows nothing:
  // the texture would be indexed with undefined integers.
  if (!(std::isfinite(u) && std::isfinite(v) && std::isfinite(w))) return look;
  const AppearanceSampler::Footprint tex = appearance_.footprint(u, v, w);
  look.opacity = tex[3];
  if (!speed_.empty()) {  // the opacity transfer on speed (fig 3.25 b)
    const double s = speed_[n] / d.speed_max;
    if (s < d.speed_low || s > d.speed_high) look.opacity = 0;
  }
  // A transparent look shows nothing: its colour is never read (the strokes'
  // tails are 44 % of that look's samples).
  if (!(look.opacity > 0) || !colour_too) return look;
  Rgb& colour = look.colour;
  const Rgb C{tex[0], tex[1], tex[2]};
  colour = C;
  if (d.cue == DepthCue::none || normal_.empty()) return look;
  const openvdb::Vec3s nv = normal_[n];
  const Vec3 N = normalize(Vec3{nv.x(), nv.y(), nv.z()});
  if (!is_finite(N)) return look;
  const double nl = std::max(0.0, dot(N, d.light));
  switch (d.cue) {
    case DepthCue::lighting: {  // eq 3.5
      const double nh = std::max(0.0, dot(N, normalize(d.light + eye)));
      const double spec = std::pow(nh, d.shininess);
      for (int k = 0; k < 3; ++k) colour[k] = C[k] * d.k_diffuse * nl + d.specular[k] * spec;
      break;
    }
    case DepthCue::silhouette: {  // eq 3.6
      const double f = std::pow(std::fabs(dot(N, eye)), d.silhouette_power);
      for (int k = 0; k < 3; ++k) colour[k] = C[k] * f + d.silhouette_color[k] * (1 - f);
      break;
    }
    case DepthCue::tone:  // eq 3.7
      for (int k = 0; k < 3; ++k) colour[k] = d.warm[k] * C[k] * nl + d.cool[k] * (1 - nl);
      break;
    case DepthCue::none: break;
  }
  return look;
}

TraceVolumeMarcher::Ray::Ray(const TraceVolumeMarcher& volume, Point3 o, Vec3 d, double t_max, double step_voxels)
    : volume_(&volume), o_(o), d_(d), eye_(-d) {
  double t0 = 0, t1 = t_max;
  if (!clip_ray(volume.box_, o, d, t0, t1)) return;  // the cursor has no steps
  const DenseVolume& dv = volume.alpha_;
  const double step = dv.voxel * (step_voxels > 0 ? step_voxels : volume.desc_.step_voxels);
  const Vec3 io{(o.x - dv.origin.x()) / dv.voxel, (o.y - dv.origin.y()) / dv.voxel, (o.z - dv.origin.z()) / dv.voxel};
  // Midpoint rule at t0 + s * step, as the other volumes (DenseVolume::MarchCursor).
  cursor_ = dv.begin_march(io, d / dv.voxel, t0, t1, step);
}

void TraceVolumeMarcher::Ray::advance(double t_limit, double& transmittance, Rgb& radiance) {
  volume_->take<false>(*this, t_limit, transmittance, radiance);
}

template <bool shadow>
void TraceVolumeMarcher::take(Ray& ray, double t_limit, double& transmittance, Rgb& radiance) const {
  const DenseVolume& dv = alpha_;
  dv.march_until(
      ray.cursor_, t_limit, [&] { return transmittance > 1e-4; },
      [&](double tm, double dt, double x, double y, double z, bool inside) {
        // The nearest voxel holds the tuple (the voxelizer gives the voxels around a
        // line its tuple too, so this never reads the background).
        if (!(x > -0.5 && y > -0.5 && z > -0.5)) return;  // lround would give -1 (rejected below it)
        const int i = int(x + 0.5), j = int(y + 0.5), k = int(z + 0.5);  // rounding, for x > -1/2
        if (i >= dv.nx || j >= dv.ny || k >= dv.nz) return;
        // Samples half a voxel apart share their nearest voxel about every other
        // time: its look is kept until the nearest voxel changes. A sample whose
        // kept look is transparent shows nothing whatever its coverage, so its
        // trilinear alpha is not read (the strokes' tails).
        int* last = ray.last_;
        const bool same_voxel = i == last[0] && j == last[1] && k == last[2];
        if (same_voxel && !(ray.look_.opacity > 0)) return;
        const double alpha = inside ? dv.sample_inside(x, y, z) : dv.sample(x, y, z);
        if (!(alpha > 0)) return;
        if (!same_voxel) {
          ray.look_ = look_at(id_.where(box_min_.x() + i, box_min_.y() + j, box_min_.z() + k), ray.eye_, !shadow);
          last[0] = i, last[1] = j, last[2] = k;
        }
        const VoxelLook& look = ray.look_;
        double a = alpha * look.opacity;
        if (!desc_.clip_planes.empty()) {
          const Point3 p = ray.o_ + ray.d_ * tm;
          for (const auto& c : desc_.clip_planes)  // volume culling (sec. 3.6)
            if (c[0] * p.x + c[1] * p.y + c[2] * p.z + c[3] < 0) a = 0;
        }
        if (!(a > 0)) return;
        const double f = shadow ? 0.0 : desc_.emission * a;
        const Rgb& colour = look.colour;
        const Rgb e{f * colour[0], f * colour[1], f * colour[2]};
        if (dt == full_step_.dt && a <= 1) full_step_.step(a, e, transmittance, radiance);
        else emit_and_absorb(desc_.absorption * a, e, dt, transmittance, radiance);
      });
}

void TraceVolumeMarcher::attenuate(Point3 o, Vec3 d, double t_max, double step_voxels, double& transmittance) const {
  Ray ray(*this, o, d, t_max, step_voxels);
  Rgb nothing{0, 0, 0};  // a shadow ray emits nothing: e is 0, so this stays 0
  take<true>(ray, std::numeric_limits<double>::infinity(), transmittance, nothing);
}

}  // namespace flowscene

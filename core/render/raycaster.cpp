#include "render/raycaster.h"

#include "io/vdb_file.h"
#include "render/camera.h"
#include "render/dense_volume.h"
#include "render/emission_absorption.h"
#include "render/isosurface_render.h"
#include "render/trace_volume_render.h"
#include "scene/manifest.h"
#include "shape/colormap.h"
#include "shape/mesh.h"
#include "util/errors.h"
#include "util/format_number.h"
#include "util/hash.h"

#include <embree3/rtcore.h>
#include <openvdb/openvdb.h>
#include <openvdb/tools/Interpolation.h>
#include <tbb/parallel_for.h>

#include <array>
#include <atomic>
#include <chrono>
#include <cmath>
#include <numbers>
#include <limits>
#include <memory>
#include <mutex>
#include <optional>

namespace flowscene {

namespace {

using Clock = std::chrono::steady_clock;
double seconds_since(Clock::time_point t) { return std::chrono::duration<double>(Clock::now() - t).count(); }

struct CurveGeometry {
  CurvesData data;
  std::vector<std::uint32_t> segment_start;  // first vertex of each Embree segment
  // A lone point becomes a zero-length segment (a sphere) between two copies of
  // it appended after the data's vertices: Embree vertex points() + 2m and + 2m + 1
  // are copies of data vertex lone_points[m].
  std::vector<std::uint32_t> lone_points;
  std::size_t points() const { return data.radius.size(); }
  // The data vertex behind an Embree vertex.
  std::uint32_t source(std::uint32_t v) const { return v < points() ? v : lone_points[(v - points()) / 2]; }
  Shading shading = Shading::emission;
};

// Triangles: a section's mesh, or a glyph shape placed at every instance.
struct MeshGeometry {
  TriangleMesh mesh;
  Shading shading = Shading::emission;
};

TriangleMesh to_mesh(const MeshData& d, bool face_colors) {
  TriangleMesh m;
  m.face_colors = face_colors;
  for (std::size_t i = 0; i < d.positions.size(); i += 3) m.positions.push_back({d.positions[i], d.positions[i + 1], d.positions[i + 2]});
  for (std::size_t i = 0; i < d.triangles.size(); i += 3) m.triangles.push_back({d.triangles[i], d.triangles[i + 1], d.triangles[i + 2]});
  for (std::size_t i = 0; i < d.color.size(); i += 3) m.colors.push_back({d.color[i], d.color[i + 1], d.color[i + 2]});
  return m;
}

// An overlay in linear colour with straight alpha, and the pixels it covers.
struct OverlayGeometry {
  Image image;
  int x0 = 0, y0 = 0, x1 = 0, y1 = 0;
};

// A direction within a sun's disc of angular diameter angle_deg around `centre`:
// (u, v) in [0, 1)^2 mapped onto the disc by the concentric map (render/camera.h),
// so a stratified grid of (u, v) stays stratified on the disc.
Vec3 disc_direction(Vec3 centre, double angle_deg, double u, double v) {
  double x, y;
  concentric_disc(u, v, x, y);
  if (x == 0 && y == 0) return centre;
  const double radius = std::tan(angle_deg * std::numbers::pi / 360.0);
  Vec3 e1, e2;
  frame_around(centre, e1, e2);
  return normalize(centre + (e1 * x + e2 * y) * radius);
}

struct VolumeGeometry {
  openvdb::FloatGrid::Ptr grid;
  openvdb::Vec3SGrid::Ptr color;  // per-voxel colour (vector volumes), or null
  std::optional<DenseVolume> dense;  // when the grid is axis-aligned with uniform voxels and fits
  VolumeDesc desc;
  Bounds3 world_box;  // active voxels, padded by one voxel, in world space
  double voxel = 1;
};

// A dense volume's march along one ray, in pieces (DenseVolume::MarchCursor), as
// TraceVolumeMarcher::Ray: `tabulated`, each full step goes through the volume's
// StepTable (volumes without colours; every volume on shadow rays, which need
// only its transmittance); otherwise each sample is evaluated with the voxels'
// colours. The last, partial step is evaluated exactly.
class DenseVolumeRay {
 public:
  DenseVolumeRay(const VolumeGeometry& vol, const StepTable& table, double step, Point3 o, Vec3 d, double t0,
                 double t1, bool tabulated)
      : vol_(&vol), table_(&table), step_(step), tabulated_(tabulated) {
    const DenseVolume& dense = *vol.dense;
    const Vec3 io{(o.x - dense.origin.x()) / dense.voxel, (o.y - dense.origin.y()) / dense.voxel,
                  (o.z - dense.origin.z()) / dense.voxel};
    cursor_ = dense.begin_march(io, d / dense.voxel, t0, t1, step);
  }
  double next_t() const { return cursor_.next_t(); }
  // Takes the steps that start before t_limit, and at least the next one.
  void advance(double t_limit, double& transmittance, Rgb& radiance) {
    const DenseVolume& dense = *vol_->dense;
    const VolumeDesc& desc = vol_->desc;
    auto keep_going = [&] { return transmittance > 1e-4; };
    if (tabulated_) {
      const double lo = desc.value_min, inv_range = 1.0 / (desc.value_max - desc.value_min);
      dense.march_until(cursor_, t_limit, keep_going, [&](double, double dt, double x, double y, double z, bool inside) {
        const double tv = ((inside ? dense.sample_inside(x, y, z) : dense.sample(x, y, z)) - lo) * inv_range;
        if (dt == step_) {
          table_->step(tv, transmittance, radiance);
        } else {
          double opacity;
          Rgb emitted;
          desc.transfer.evaluate(clamp_unit(tv), opacity, emitted);
          emit_and_absorb(desc, opacity, emitted, dt, transmittance, radiance);
        }
      });
      return;
    }
    dense.march_until(cursor_, t_limit, keep_going, [&](double, double dt, double x, double y, double z, bool) {
      double opacity;
      Rgb unused;
      desc.transfer.evaluate(desc.normalized(dense.sample(x, y, z)), opacity, unused);
      emit_and_absorb_coloured(desc, opacity, dense.sample_color(x, y, z), dt, transmittance, radiance);
    });
  }

 private:
  const VolumeGeometry* vol_;
  const StepTable* table_;
  double step_;
  bool tabulated_;
  DenseVolume::MarchCursor cursor_;
};

class EmbreeScene {
 public:
  EmbreeScene() {
    device_ = rtcNewDevice(nullptr);
    if (!device_) throw RunError("Embree: cannot create a device");
    scene_ = rtcNewScene(device_);
  }
  ~EmbreeScene() {
    rtcReleaseScene(scene_);
    rtcReleaseDevice(device_);
  }
  EmbreeScene(const EmbreeScene&) = delete;
  EmbreeScene& operator=(const EmbreeScene&) = delete;

  // Adds round linear curves; returns the geometry id.
  unsigned add_curves(const CurveGeometry& c) {
    RTCGeometry g = rtcNewGeometry(device_, RTC_GEOMETRY_TYPE_ROUND_LINEAR_CURVE);
    const std::size_t n = c.points() + 2 * c.lone_points.size();
    auto* v = static_cast<float*>(
        rtcSetNewGeometryBuffer(g, RTC_BUFFER_TYPE_VERTEX, 0, RTC_FORMAT_FLOAT4, 4 * sizeof(float), n));
    for (std::size_t i = 0; i < n; ++i) {
      const std::uint32_t k = c.source(std::uint32_t(i));
      v[4 * i] = c.data.positions[3 * k];
      v[4 * i + 1] = c.data.positions[3 * k + 1];
      v[4 * i + 2] = c.data.positions[3 * k + 2];
      v[4 * i + 3] = c.data.radius[k];
    }
    auto* idx = static_cast<unsigned*>(rtcSetNewGeometryBuffer(g, RTC_BUFFER_TYPE_INDEX, 0, RTC_FORMAT_UINT,
                                                               sizeof(unsigned), c.segment_start.size()));
    for (std::size_t s = 0; s < c.segment_start.size(); ++s) idx[s] = c.segment_start[s];
    rtcCommitGeometry(g);
    unsigned id = rtcAttachGeometry(scene_, g);
    rtcReleaseGeometry(g);
    return id;
  }
  unsigned add_triangles(const TriangleMesh& m) {
    RTCGeometry g = rtcNewGeometry(device_, RTC_GEOMETRY_TYPE_TRIANGLE);
    auto* v = static_cast<float*>(rtcSetNewGeometryBuffer(g, RTC_BUFFER_TYPE_VERTEX, 0, RTC_FORMAT_FLOAT3,
                                                          3 * sizeof(float), m.positions.size()));
    for (std::size_t i = 0; i < m.positions.size(); ++i)
      v[3 * i] = float(m.positions[i].x), v[3 * i + 1] = float(m.positions[i].y), v[3 * i + 2] = float(m.positions[i].z);
    auto* idx = static_cast<unsigned*>(rtcSetNewGeometryBuffer(g, RTC_BUFFER_TYPE_INDEX, 0, RTC_FORMAT_UINT3,
                                                               3 * sizeof(unsigned), m.triangles.size()));
    for (std::size_t t = 0; t < m.triangles.size(); ++t)
      for (int k = 0; k < 3; ++k) idx[3 * t + std::size_t(k)] = m.triangles[t][std::size_t(k)];
    rtcCommitGeometry(g);
    unsigned id = rtcAttachGeometry(scene_, g);
    rtcReleaseGeometry(g);
    return id;
  }
  void commit() { rtcCommitScene(scene_); }
  RTCScene scene() const { return scene_; }

 private:
  RTCDevice device_ = nullptr;
  RTCScene scene_ = nullptr;
};

// Is the transfer table zero (no absorption, no emission) for every t in [lo, hi]?
// Piecewise linear: the ends and the entries between them decide.
bool invisible_over(const VolumeDesc& d, double lo, double hi) {
  auto zero_at = [&](double t) {
    const Rgb e = d.transfer.emission_at(t);
    return d.transfer.absorption_at(t) <= 0 && e[0] <= 0 && e[1] <= 0 && e[2] <= 0;
  };
  if (!zero_at(lo) || !zero_at(hi)) return false;
  for (std::size_t i = 0; i < d.transfer.t.size(); ++i)
    if (d.transfer.t[i] > lo && d.transfer.t[i] < hi && !zero_at(d.transfer.t[i])) return false;
  return true;
}

// The dense copy and its block ranges, for grids with a uniform axis-aligned
// voxel (every grid flowscene writes) of up to 2^28 voxels; others keep the tree.
void make_dense(VolumeGeometry& vol, const openvdb::CoordBBox& bbox) {
  const openvdb::math::Transform& xf = vol.grid->transform();
  if (xf.mapType() != openvdb::math::UniformScaleTranslateMap::mapType()) return;
  const openvdb::Coord dim = bbox.dim();
  if (bbox.empty() || double(dim.x()) * dim.y() * dim.z() > double(1 << 28)) return;
  DenseVolume dv;
  dv.nx = dim.x(), dv.ny = dim.y(), dv.nz = dim.z();
  dv.voxel = vol.voxel;
  dv.origin = xf.indexToWorld(bbox.min().asVec3d());
  const bool dense_color = vol.color && vol.color->transform() == xf;
  copy_to_dense(*vol.grid, bbox, dv.values);
  dv.outside = vol.grid->background();
  if (dense_color) copy_to_dense(*vol.color, bbox, dv.colors);
  const int B = DenseVolume::block;
  const double outside_t = vol.desc.normalized(dv.outside);
  dv.background_shows = !invisible_over(vol.desc, outside_t, outside_t);
  dv.bx = (dv.nx + B - 1) / B, dv.by = (dv.ny + B - 1) / B, dv.bz = (dv.nz + B - 1) / B;
  dv.shows.assign(std::size_t(dv.bx) * dv.by * dv.bz, 1);
  tbb::parallel_for(0, dv.bz, [&](int bk) {
    for (int bj = 0; bj < dv.by; ++bj)
      for (int bi = 0; bi < dv.bx; ++bi) {
        // Samples in the block read its voxels and the next one on each axis.
        float lo = 1e30f, hi = -1e30f;
        const bool inside = (bi + 1) * B < dv.nx && (bj + 1) * B < dv.ny && (bk + 1) * B < dv.nz;
        for (int k = bk * B; k <= bk * B + B; ++k)
          for (int j = bj * B; j <= bj * B + B; ++j) {
            if (inside) {  // a row of B + 1 voxels, all in the array
              const float* row = &dv.values[std::size_t(bi * B) + std::size_t(dv.nx) * (std::size_t(j) + std::size_t(dv.ny) * std::size_t(k))];
              for (int i = 0; i <= B; ++i) lo = std::min(lo, row[i]), hi = std::max(hi, row[i]);
            } else {
              for (int i = bi * B; i <= bi * B + B; ++i) lo = std::min(lo, dv.at(i, j, k)), hi = std::max(hi, dv.at(i, j, k));
            }
          }
        dv.shows[std::size_t(bi) + std::size_t(dv.bx) * (bj + std::size_t(dv.by) * bk)] =
            invisible_over(vol.desc, vol.desc.normalized(lo), vol.desc.normalized(hi)) ? 0 : 1;
      }
  });
  dv.find_clear_runs();
  vol.dense = std::move(dv);
}

VolumeGeometry load_volume(const std::filesystem::path& dir, const VolumeDesc& desc) {
  openvdb::initialize();
  const std::string path = (dir / desc.file).string();
  VolumeGeometry vol;
  vol.desc = desc;
  const std::vector<openvdb::GridBase::Ptr> grids = read_grids_in_parallel(path, {desc.grid, desc.color_grid});
  vol.grid = openvdb::gridPtrCast<openvdb::FloatGrid>(grids[0]);
  if (!desc.color_grid.empty()) {
    vol.color = openvdb::gridPtrCast<openvdb::Vec3SGrid>(grids[1]);
    if (!vol.color) throw InputError(path, "grid '" + desc.color_grid + "'", "not a Vec3 float grid");
  }
  if (!vol.grid) throw InputError(path, "grid '" + desc.grid + "'", "not a float grid");
  vol.voxel = vol.grid->voxelSize()[0];
  openvdb::CoordBBox bbox = vol.grid->evalActiveVoxelBoundingBox();
  // No active voxel: the box is inverted, and widened by one it spans 2^31
  // voxels that every ray would march. A few voxels of background draw nothing.
  if (bbox.empty()) bbox = openvdb::CoordBBox(openvdb::Coord(0), openvdb::Coord(0));
  bbox.expand(1);
  openvdb::Vec3d a = vol.grid->indexToWorld(bbox.min().asVec3d()), b = vol.grid->indexToWorld(bbox.max().asVec3d());
  vol.world_box = {{std::min(a.x(), b.x()), std::min(a.y(), b.y()), std::min(a.z(), b.z())},
                   {std::max(a.x(), b.x()), std::max(a.y(), b.y()), std::max(a.z(), b.z())}};
  make_dense(vol, bbox);
  return vol;
}

}  // namespace

Image render_reference(const std::filesystem::path& manifest_file, const ReferenceOptions& options,
                       ReferenceStats* stats, const ProgressCallback& progress) {
  // An override within the manifest's own bounds (a step of 1e-9 voxels would
  // march 10^11 samples a ray and never finish).
  if (options.step_voxels != 0 && !valid_step_voxels(options.step_voxels)) {
    std::string message = "reference: a ray-march step of ";
    append_general(message, options.step_voxels, 6);
    throw UsageError(message + " voxels; it must lie within 0.01 .. 100 (0: each volume's own)");
  }
  auto t_load = Clock::now();
  const Manifest m = read_manifest(manifest_file);
  const std::filesystem::path dir = manifest_file.parent_path();
  const int width = options.width > 0 ? options.width : m.render.width;
  const int height = options.height > 0 ? options.height : m.render.height;

  std::vector<CurveGeometry> curves;
  for (const auto& cd : m.curves) {
    CurveGeometry g;
    g.data = read_curves_file(dir / cd.file, cd.curves, cd.points);
    g.shading = cd.shading;
    for (std::size_t c = 0; c + 1 < g.data.offsets.size(); ++c) {
      std::uint32_t b = g.data.offsets[c], e = g.data.offsets[c + 1];
      if (e - b == 1) {  // a lone point: a zero-length segment between two copies of it, a sphere
        g.segment_start.push_back(std::uint32_t(g.points() + 2 * g.lone_points.size()));
        g.lone_points.push_back(b);
      }
      for (std::uint32_t k = b; k + 1 < e; ++k) g.segment_start.push_back(k);
    }
    curves.push_back(std::move(g));
  }
  std::vector<VolumeGeometry> volumes;
  for (const auto& vd : m.volumes) volumes.push_back(load_volume(dir, vd));
  std::vector<TraceVolumeMarcher> trace_volumes;
  for (const auto& td : m.trace_volumes) trace_volumes.emplace_back(dir, td);
  std::vector<IsosurfaceMarcher> isosurfaces;
  for (const auto& id : m.isosurfaces) isosurfaces.emplace_back(dir, id);
  std::vector<MeshGeometry> meshes;
  for (const auto& md : m.meshes) meshes.push_back({to_mesh(read_mesh_file(dir / md.file, md), md.face_colors), md.shading});
  for (const auto& gd : m.glyphs) {
    const TriangleMesh shape = to_mesh(read_mesh_file(dir / gd.shape.file, gd.shape), gd.shape.face_colors);
    const GlyphsData data = read_glyphs_file(dir / gd.file, gd.instances);
    GlyphInstances instances;
    for (std::size_t i = 0; i < gd.instances; ++i) {
      instances.position.push_back({data.position[3 * i], data.position[3 * i + 1], data.position[3 * i + 2]});
      instances.vector.push_back({data.vector[3 * i], data.vector[3 * i + 1], data.vector[3 * i + 2]});
      instances.color.push_back({data.color[3 * i], data.color[3 * i + 1], data.color[3 * i + 2]});
    }
    meshes.push_back({place_instances(shape, instances), gd.shading});
  }
  std::vector<OverlayGeometry> overlays;
  for (const auto& od : m.overlays) {
    OverlayGeometry o;
    o.image = read_image(dir / od.file);
    decode_srgb(o.image);
    o.x0 = int(std::lround(od.rect[0] * width)), o.x1 = int(std::lround(od.rect[2] * width));
    o.y0 = int(std::lround(od.rect[1] * height)), o.y1 = int(std::lround(od.rect[3] * height));
    overlays.push_back(std::move(o));
  }
  const double load_seconds = seconds_since(t_load);

  auto t_build = Clock::now();
  EmbreeScene embree;
  struct Hit {
    const CurveGeometry* curve = nullptr;
    const MeshGeometry* mesh = nullptr;
  };
  std::vector<Hit> by_geom_id;
  auto record = [&](unsigned id, Hit hit) {
    if (by_geom_id.size() <= id) by_geom_id.resize(id + 1);
    by_geom_id[id] = hit;
  };
  for (const auto& c : curves)
    if (!c.segment_start.empty()) record(embree.add_curves(c), {&c, nullptr});
  for (const auto& g : meshes)
    if (!g.mesh.triangles.empty()) record(embree.add_triangles(g.mesh), {nullptr, &g});
  embree.commit();
  const double build_seconds = seconds_since(t_build);

  auto t_render = Clock::now();
  Camera camera(m.camera, width, height);
  const Rgb bg = m.render.background;
  // A lens needs more rays per pixel than antialiasing alone: up to 8 x 8.
  const int aa = pixel_grid_side(m.render.samples, camera.depth_of_field() ? 8 : options.aa_max);
  std::vector<Vec3> light_dirs;
  for (const auto& l : m.lights) light_dirs.push_back(normalize(-l.direction));
  const double scene_scale = std::max(length(m.bounds.extent()), 1e-12);  // for shadow-ray offsets

  // Radiance along one ray: volumes in front of the first surface, then the surface
  // (or the background, unless it is transparent) attenuated by the volumes'
  // transmittance; see_through is what of the background shows (0 behind a surface).
  const bool transparent = m.render.transparent;
  const SurfaceStyle& style = m.render.style;
  struct RaySample {
    Rgb radiance;
    double see_through;
  };
  // Dense volumes without a colour grid step through a table of the full step
  // (render/emission_absorption.h, StepTable); the others evaluate each sample.
  auto volume_step = [&](const VolumeGeometry& vol) {
    return vol.voxel * (options.step_voxels > 0 ? options.step_voxels : vol.desc.step_voxels);
  };
  // Every dense volume's table; camera rays use it where no colour grid changes the
  // emission, shadow rays (transmittance only) everywhere.
  std::vector<std::optional<StepTable>> step_tables(volumes.size());
  for (std::size_t v = 0; v < volumes.size(); ++v)
    if (volumes[v].dense) step_tables[v].emplace(volumes[v].desc, volume_step(volumes[v]));
  // Does a surface (Embree's or an isosurface) lie along the shadow ray from `from`?
  auto occluded = [&](Point3 from, Vec3 towards) {
    RTCRay shadow{};
    shadow.org_x = float(from.x), shadow.org_y = float(from.y), shadow.org_z = float(from.z);
    shadow.dir_x = float(towards.x), shadow.dir_y = float(towards.y), shadow.dir_z = float(towards.z);
    shadow.tnear = 0.0f;
    shadow.tfar = std::numeric_limits<float>::infinity();
    shadow.mask = ~0u;
    RTCIntersectContext shadow_ctx;
    rtcInitIntersectContext(&shadow_ctx);
    rtcOccluded1(embree.scene(), &shadow_ctx, &shadow);
    if (shadow.tfar < 0) return true;  // Embree marks an occluded ray with tfar = -inf
    for (const auto& iso : isosurfaces)
      if (iso.first_hit(from, towards, 0.0, std::numeric_limits<double>::infinity())) return true;
    return false;
  };
  // How much of a sun reaches `from` along `towards`: 0 behind a surface, else the
  // transmittance of the volumes and trace volumes in between (Blender and POV-Ray
  // let volumes shade what lies behind them too).
  auto sun_visibility = [&](Point3 from, Vec3 towards) {
    if (occluded(from, towards)) return 0.0;
    double transmittance = 1.0;
    Rgb unused{0, 0, 0};
    const double beyond = std::numeric_limits<double>::infinity();
    for (std::size_t v = 0; v < volumes.size() && transmittance > 1e-4; ++v) {
      if (!step_tables[v]) continue;
      double t0 = 0, t1 = beyond;
      if (!clip_ray(volumes[v].world_box, from, towards, t0, t1)) continue;
      // Transmittance only: the table's, whatever colours the volume emits.
      DenseVolumeRay(volumes[v], *step_tables[v], volume_step(volumes[v]), from, towards, t0, t1, /*tabulated=*/true)
          .advance(beyond, transmittance, unused);
    }
    for (std::size_t v = 0; v < trace_volumes.size() && transmittance > 1e-4; ++v)
      trace_volumes[v].attenuate(from, towards, beyond, options.step_voxels, transmittance);
    return transmittance;
  };
  // disc_u, disc_v in [0, 1): where on each sun's disc this ray's shadow ray aims.
  auto trace = [&](Point3 o, Vec3 d, double disc_u, double disc_v) -> RaySample {
    RTCIntersectContext ctx;
    rtcInitIntersectContext(&ctx);
    RTCRayHit rh{};
    rh.ray.org_x = float(o.x), rh.ray.org_y = float(o.y), rh.ray.org_z = float(o.z);
    rh.ray.dir_x = float(d.x), rh.ray.dir_y = float(d.y), rh.ray.dir_z = float(d.z);
    rh.ray.tnear = 0.0f;
    rh.ray.tfar = std::numeric_limits<float>::infinity();
    rh.ray.mask = ~0u;
    rh.hit.geomID = RTC_INVALID_GEOMETRY_ID;
    rtcIntersect1(embree.scene(), &ctx, &rh);

    Rgb surface = bg;
    double t_surface = std::numeric_limits<double>::infinity();
    bool hit_surface = false;
    Rgb albedo{0, 0, 0};
    Shading shading = Shading::emission;
    Vec3 normal{0, 0, 1};
    double specular = 0, shininess = 1;
    if (rh.hit.geomID != RTC_INVALID_GEOMETRY_ID) {
      hit_surface = true;
      t_surface = rh.ray.tfar;
      const Hit& hit = by_geom_id[rh.hit.geomID];
      if (hit.curve) {
        const CurveGeometry& g = *hit.curve;
        const std::uint32_t v0 = g.source(g.segment_start[rh.hit.primID]);
        const std::uint32_t v1 = g.source(g.segment_start[rh.hit.primID] + 1);
        const double u = std::clamp(double(rh.hit.u), 0.0, 1.0);
        for (int k = 0; k < 3; ++k) albedo[k] = (1 - u) * g.data.color[3 * v0 + k] + u * g.data.color[3 * v1 + k];
        shading = g.shading;
      } else {
        const TriangleMesh& mesh = hit.mesh->mesh;
        if (mesh.face_colors) {
          albedo = mesh.colors[rh.hit.primID];
        } else {  // Embree's barycentrics: p = (1 - u - v) p0 + u p1 + v p2
          const auto& t = mesh.triangles[rh.hit.primID];
          const double u = rh.hit.u, v = rh.hit.v;
          for (int k = 0; k < 3; ++k)
            albedo[k] = (1 - u - v) * mesh.colors[t[0]][k] + u * mesh.colors[t[1]][k] + v * mesh.colors[t[2]][k];
        }
        shading = hit.mesh->shading;
      }
      normal = normalize(Vec3{rh.hit.Ng_x, rh.hit.Ng_y, rh.hit.Ng_z});
    }
    // Isosurfaces in front of the first Embree surface take its place.
    for (const auto& iso : isosurfaces)
      if (auto h = iso.first_hit(o, d, 0.0, t_surface)) {
        hit_surface = true;
        t_surface = h->t;
        albedo = iso.desc().color, shading = iso.desc().shading, normal = h->normal;
        specular = iso.desc().specular, shininess = iso.desc().shininess;
      }
    if (hit_surface) {
      Vec3 n = normal;  // facing the eye: every renderer shades both sides alike
      if (dot(n, d) > 0) n = -n;
      if (style.tone) {
        surface = style.toned(albedo, dot(n, style.light));
      } else if (shading == Shading::emission) {
        surface = albedo;
      } else {
        double light = 0.12, highlight = 0;
        // Each sun lights the point unless a surface lies between: a shadow ray to a
        // point of its disc (angle_deg across), dimmed by the volumes it crosses.
        const Point3 at = o + d * t_surface;
        for (std::size_t l = 0; l < light_dirs.size(); ++l) {
          const double cosine = dot(n, light_dirs[l]);
          if (cosine <= 0) continue;
          const Point3 from = at + n * (1e-4 * scene_scale);
          const Vec3 towards = m.lights[l].soft_shadows()
                                   ? disc_direction(light_dirs[l], m.lights[l].angle_deg, disc_u, disc_v)
                                   : light_dirs[l];
          const double visible = sun_visibility(from, towards);
          if (visible <= 0) continue;
          light += m.lights[l].intensity * 0.85 * cosine * visible;
          // Blinn-Phong highlight (isosurfaces): H halfway between the light and the eye.
          if (specular > 0)
            highlight += m.lights[l].intensity * specular * visible *
                         std::pow(std::max(0.0, dot(n, normalize(light_dirs[l] - d))), shininess);
        }
        for (int k = 0; k < 3; ++k) surface[k] = albedo[k] * light + highlight;
      }
      if (style.silhouette) {
        const double s = style.edge_weight(dot(n, d));
        for (int k = 0; k < 3; ++k) surface[k] = s * surface[k] + (1 - s) * style.silhouette_color[k];
      }
    }

    Rgb radiance{0, 0, 0};
    double transmittance = 1.0;
    // Dense volumes and trace volumes are marched in pieces and their steps taken
    // in depth order, so that where they overlap each one's light is dimmed by
    // what lies in front of it (up to max_interleaved of them; any others, and
    // volumes without a dense array, one after another as before).
    constexpr std::size_t max_interleaved = 8;
    std::optional<DenseVolumeRay> dense_rays[max_interleaved];
    std::optional<TraceVolumeMarcher::Ray> trace_rays[max_interleaved];
    std::size_t n_dense = 0, n_trace = 0;
    for (std::size_t v = 0; v < volumes.size(); ++v) {
      const VolumeGeometry& vol = volumes[v];
      double t0 = 0, t1 = t_surface;
      if (!clip_ray(vol.world_box, o, d, t0, t1)) continue;
      const double step = volume_step(vol);
      if (vol.dense && (!vol.color || !vol.dense->colors.empty())) {
        DenseVolumeRay ray(vol, *step_tables[v], step, o, d, t0, t1, !vol.color);
        if (n_dense < max_interleaved) dense_rays[n_dense++].emplace(ray);
        else ray.advance(std::numeric_limits<double>::infinity(), transmittance, radiance);
        continue;
      }
      auto acc = vol.grid->getConstAccessor();
      openvdb::tools::GridSampler<openvdb::FloatGrid::ConstAccessor, openvdb::tools::BoxSampler> sampler(
          acc, vol.grid->transform());
      std::optional<openvdb::Vec3SGrid::ConstAccessor> color_acc;
      std::optional<openvdb::tools::GridSampler<openvdb::Vec3SGrid::ConstAccessor, openvdb::tools::BoxSampler>>
          color_sampler;
      if (vol.color) {
        color_acc.emplace(vol.color->getConstAccessor());
        color_sampler.emplace(*color_acc, vol.color->transform());
      }
      const DenseVolume* dense = vol.dense ? &*vol.dense : nullptr;
      // The ray in dense index space (uniform voxels: the same t as in world space).
      Vec3 io, id;
      if (dense) {
        io = Vec3{(o.x - dense->origin.x()) / dense->voxel, (o.y - dense->origin.y()) / dense->voxel,
                  (o.z - dense->origin.z()) / dense->voxel};
        id = d / dense->voxel;
      }
      // Midpoint rule per step; within a step the medium is taken as homogeneous so
      // emission and absorption integrate exactly: L += T * e * (1 - exp(-sa*dt)) / sa.
      // Steps sit at t0 + s * step whatever is skipped, so skipping changes nothing.
      for (long long s_index = 0; transmittance > 1e-4; ++s_index) {
        const double t = t0 + double(s_index) * step;
        if (!(t < t1)) break;
        const double dt = std::min(step, t1 - t), tm = t + 0.5 * dt;
        const Point3 p = o + d * tm;
        const double x = io.x + id.x * tm, y = io.y + id.y * tm, z = io.z + id.z * tm;  // dense index space
        double value;
        if (dense) {
          if (!dense->block_shows(x, y, z)) {
            // Jump to the first step whose midpoint lies past this block.
            const double exit = dense->block_exit(io, id, x, y, z);
            const long long next = (long long)std::ceil((exit - t0) / step - 0.5);
            if (next > s_index && exit < 1e300) s_index = next - 1;
            continue;
          }
          value = dense->sample(x, y, z);
        } else {
          value = sampler.wsSample(openvdb::Vec3d(p.x, p.y, p.z));
        }
        // The transfer table (manifest): t from the grid value, then A(t) and E(t).
        const double tv = vol.desc.normalized(value);
        double opacity;
        Rgb emitted;
        vol.desc.transfer.evaluate(tv, opacity, emitted);
        if (color_sampler) {  // dense colours, when there are, took DenseVolumeRay above
          emit_and_absorb_coloured(vol.desc, opacity, color_sampler->wsSample(openvdb::Vec3d(p.x, p.y, p.z)), dt,
                                   transmittance, radiance);
          continue;
        }
        if (opacity <= 0 && emitted[0] <= 0 && emitted[1] <= 0 && emitted[2] <= 0) continue;
        emit_and_absorb(vol.desc, opacity, emitted, dt, transmittance, radiance);
      }
    }
    for (const auto& tv : trace_volumes) {
      TraceVolumeMarcher::Ray ray(tv, o, d, t_surface, options.step_voxels);
      if (n_trace < max_interleaved) trace_rays[n_trace++].emplace(ray);
      else ray.advance(std::numeric_limits<double>::infinity(), transmittance, radiance);
    }
    // The piece whose next step starts first takes its steps up to where the next
    // one of another piece starts. Pieces on one lattice start their steps
    // together: those ties go to each of them in turn (red, blue, blue, red, ...
    // for two), so that the first-order error of taking two media one after the
    // other in a step cancels over two steps (Strang splitting).
    std::size_t ties = 0;
    while (transmittance > 1e-4) {
      double first = std::numeric_limits<double>::infinity(), second = first;
      std::size_t tied = 0;
      auto consider = [&](double t) {
        if (t < first) second = first, first = t, tied = 1;
        else if (t == first) ++tied, second = t;
        else if (t < second) second = t;
      };
      for (std::size_t i = 0; i < n_dense; ++i) consider(dense_rays[i]->next_t());
      for (std::size_t i = 0; i < n_trace; ++i) consider(trace_rays[i]->next_t());
      if (!(first < std::numeric_limits<double>::infinity())) break;  // every piece is done
      // The pick-th of the pieces starting at `first` (in manifest order, scalar volumes first).
      std::size_t pick = tied > 1 ? ties++ % tied : 0, which = 0;
      int kind = -1;
      for (std::size_t i = 0; i < n_dense && kind < 0; ++i)
        if (dense_rays[i]->next_t() == first && pick-- == 0) kind = 0, which = i;
      for (std::size_t i = 0; i < n_trace && kind < 0; ++i)
        if (trace_rays[i]->next_t() == first && pick-- == 0) kind = 1, which = i;
      if (kind == 0) dense_rays[which]->advance(second, transmittance, radiance);
      else trace_rays[which]->advance(second, transmittance, radiance);
    }
    const bool background = !hit_surface;
    if (!(background && transparent))
      for (int k = 0; k < 3; ++k) radiance[k] += transmittance * surface[k];
    return {radiance, background ? transmittance : 0.0};
  };

  Image image(width, height);
  std::atomic<int> tiles_done{0};
  std::mutex progress_mutex;
  // Square tiles rather than rows: neighbouring rays read neighbouring voxels, so
  // a tile's rays share the cache (256^3 volumes do not fit in it). Each pixel is
  // computed the same way whichever thread takes its tile.
  constexpr int tile = 8;
  const int tiles_x = (width + tile - 1) / tile, tiles_y = (height + tile - 1) / tile;
  tbb::parallel_for(0, tiles_x * tiles_y, [&](int tile_index) {
    const int tx = tile_index % tiles_x, ty = tile_index / tiles_x;
    for (int y = ty * tile; y < std::min(height, ty * tile + tile); ++y)
    for (int x = tx * tile; x < std::min(width, tx * tile + tile); ++x) {
      // Lens points: one per stratum of an aa x aa grid over the lens, strata dealt
      // to the pixel's rays in an order shuffled per pixel (Fisher-Yates on a hash),
      // so where a ray crosses the pixel says nothing of where it crosses the lens
      // (a fixed pairing shrinks or skews the blur), jittered within the stratum.
      std::array<int, 64> lens_stratum{};  // aa <= 8 under depth of field
      if (camera.depth_of_field()) {
        for (int k = 0; k < aa * aa; ++k) lens_stratum[std::size_t(k)] = k;
        for (int k = aa * aa - 1; k > 0; --k)
          std::swap(lens_stratum[std::size_t(k)],
                    lens_stratum[std::size_t(std::min(k, int(hash01(x, y, k, 0x1e45) * (k + 1))))]);
      }
      Rgb sum{0, 0, 0};
      double see_through = 0;
      for (int sy = 0; sy < aa; ++sy)
        for (int sx = 0; sx < aa; ++sx) {
          const int stratum = lens_stratum[std::size_t(sy * aa + sx)];
          const double lens_u = (stratum % aa + hash01(x, y, stratum, 0x1e46)) / aa;
          const double lens_v = (stratum / aa + hash01(x, y, stratum, 0x1e47)) / aa;
          const CameraRay ray = camera.ray(x + (sx + 0.5) / aa, y + (sy + 0.5) / aa, lens_u, lens_v);
          // Each sub-pixel ray aims its shadow rays at another point of the suns'
          // discs (stratified, rows reversed so disc and pixel positions do not
          // correlate): over the pixel the shadows soften by the discs' size.
          const RaySample c = trace(ray.origin, ray.direction, (sx + 0.5) / aa, (aa - sy - 0.5) / aa);
          for (int k = 0; k < 3; ++k) sum[k] += c.radiance[k];
          see_through += c.see_through;
        }
      // Transparent: the average radiance is premultiplied by the coverage
      // 1 - see_through; the file holds straight alpha, so divide it out.
      float* px = image.pixel(x, y);
      const double alpha = transparent ? 1.0 - see_through / (aa * aa) : 1.0;
      for (int k = 0; k < 3; ++k) px[k] = alpha > 1e-6 ? float(sum[k] / (aa * aa) / alpha) : 0.0f;
      px[3] = float(alpha);
      // Overlays on top, nearest texel: straight alpha over the picture.
      for (const auto& o : overlays) {
        if (x < o.x0 || x >= o.x1 || y < o.y0 || y >= o.y1) continue;
        const int sx = std::min(o.image.width - 1, int((x - o.x0 + 0.5) / (o.x1 - o.x0) * o.image.width));
        const int sy = std::min(o.image.height - 1, int((y - o.y0 + 0.5) / (o.y1 - o.y0) * o.image.height));
        const float* c = o.image.pixel(sx, sy);
        const float a = c[3] + px[3] * (1 - c[3]);
        for (int k = 0; k < 3; ++k) px[k] = a > 0 ? (c[3] * c[k] + (1 - c[3]) * px[3] * px[k]) / a : 0.0f;
        px[3] = a;
      }
    }
    int done = ++tiles_done;
    if (progress) {
      std::lock_guard lock(progress_mutex);
      progress("reference", double(done) / (tiles_x * tiles_y));
    }
  });
  if (stats) {
    stats->load_seconds = load_seconds;
    stats->build_seconds = build_seconds;
    stats->render_seconds = seconds_since(t_render);
    stats->rays = (long long)width * height * aa * aa;
  }
  return image;
}

}  // namespace flowscene

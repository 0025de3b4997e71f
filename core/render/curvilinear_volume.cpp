#include "render/curvilinear_volume.h"

#include "render/camera.h"
#include "render/emission_absorption.h"
#include "util/errors.h"

#include <embree3/rtcore.h>
#include <tbb/parallel_for.h>

#include <algorithm>
#include <atomic>
#include <cmath>
#include <limits>

namespace flowscene {

namespace {

// The index direction and side of face f (CurvilinearGrid's face numbering).
int face_axis(int f) { return f / 2; }
int face_side(int f) { return f % 2; }
int opposite(int f) { return f ^ 1; }

struct CellId {
  int block = -1, i = 0, j = 0, k = 0;
};

class Walker {
 public:
  Walker(const CurvilinearGrid& grid, const CurvilinearVolumeOptions& options) : grid_(grid), opt_(options) {
    if (opt_.node_values.size() != grid.blocks().size()) throw UsageError("curvilinear volume: one value array per block");
    for (std::size_t b = 0; b < grid.blocks().size(); ++b)
      if (opt_.node_values[b].size() != grid.blocks()[b].dims.count())
        throw UsageError("curvilinear volume: block " + std::to_string(b + 1) + " needs one value per node");
    const Bounds3 box = grid.bounds();
    scale_ = length(box.extent());
    cell_length_ = opt_.cell_length > 0 ? opt_.cell_length : scale_ / std::sqrt(3.0) / std::cbrt(double(grid.cell_count()));
    build_boundary();
  }
  ~Walker() {
    rtcReleaseScene(scene_);
    rtcReleaseDevice(device_);
  }
  Walker(const Walker&) = delete;
  Walker& operator=(const Walker&) = delete;

  // Radiance along one ray, composited over the background.
  Rgb trace(Point3 o, Vec3 d, CurvilinearVolumeStats& stats) const {
    double transmittance = 1;
    Rgb radiance{0, 0, 0};
    double t = 0;
    CellId cell;
    int entry = -1;
    for (int entries = 0; entries < 64 && transmittance > 1e-4; ++entries) {
      if (!enter(o, d, t, cell, entry)) break;
      if (entries > 0) ++stats.reentries;
      // Walk through the block; every step moves t forward, and a block has finitely
      // many cells, so the walk ends.
      const CurvilinearBlock& B = grid_.blocks()[std::size_t(cell.block)];
      const long long max_cells = 4 * (long long)(B.dims.nx + B.dims.ny + B.dims.nz) * 64;
      for (long long n = 0; n < max_cells && transmittance > 1e-4; ++n) {
        int exit_face = -1;
        const double t_out = exit_of(cell, o, d, t, entry, exit_face);
        if (exit_face < 0) {
          // A numerical graze along an edge or a corner: go on from the cell that
          // holds a point just beyond, or search the boundary again from there.
          ++stats.lost;
          t += 1e-7 * scale_;
          CellLocation loc{cell.block, cell.i, cell.j, cell.k};
          if (!grid_.locate(o + d * t, loc) || loc.block != cell.block) break;
          cell = {loc.block, loc.i, loc.j, loc.k};
          entry = -1;
          continue;
        }
        ++stats.cells_crossed;
        integrate(cell, o, d, t, t_out, transmittance, radiance);
        t = t_out;
        // Across that face: the neighbour in the block, or out of the block.
        int idx[3] = {cell.i, cell.j, cell.k};
        const int limit[3] = {B.dims.nx - 2, B.dims.ny - 2, B.dims.nz - 2};
        const int axis = face_axis(exit_face);
        idx[axis] += face_side(exit_face) ? 1 : -1;
        if (idx[axis] < 0 || idx[axis] > limit[axis]) break;
        cell = {cell.block, idx[0], idx[1], idx[2]};
        entry = opposite(exit_face);
      }
    }
    for (int c = 0; c < 3; ++c) radiance[c] += transmittance * opt_.background[c];
    return radiance;
  }

 private:
  // The first boundary face hit beyond t (Embree over the blocks' outer faces).
  // The Embree scene holds the faces as float triangle pairs, which can lie a little
  // off the bilinear patches; each hit is refined on the patch itself, and a hit
  // whose patch crossing is not beyond t (the face the walk just left) is skipped.
  bool enter(Point3 o, Vec3 d, double& t, CellId& cell, int& entry) const {
    float from = float(t + 1e-6 * scale_);
    for (int tries = 0; tries < 16; ++tries) {
      RTCIntersectContext ctx;
      rtcInitIntersectContext(&ctx);
      RTCRayHit rh{};
      rh.ray.org_x = float(o.x), rh.ray.org_y = float(o.y), rh.ray.org_z = float(o.z);
      rh.ray.dir_x = float(d.x), rh.ray.dir_y = float(d.y), rh.ray.dir_z = float(d.z);
      rh.ray.tnear = from;
      rh.ray.tfar = std::numeric_limits<float>::infinity();
      rh.ray.mask = 0xFFFFFFFF;
      rh.hit.geomID = RTC_INVALID_GEOMETRY_ID;
      rtcIntersect1(scene_, &ctx, &rh);
      if (rh.hit.geomID == RTC_INVALID_GEOMETRY_ID) return false;
      const BoundaryFace& bf = boundary_[rh.hit.primID / 2];
      double best = std::numeric_limits<double>::infinity(), hits[2];
      const int n = grid_.face_hits(bf.cell.block, bf.cell.i, bf.cell.j, bf.cell.k, bf.face, o, d, hits);
      for (int m = 0; m < n; ++m)
        if (std::fabs(hits[m] - rh.ray.tfar) < std::fabs(best - rh.ray.tfar)) best = hits[m];
      if (!std::isfinite(best)) best = double(rh.ray.tfar);
      if (best > t + 1e-9 * scale_) {
        cell = bf.cell, entry = bf.face, t = best;
        return true;
      }
      from = std::nextafter(rh.ray.tfar, std::numeric_limits<float>::infinity());
    }
    return false;
  }


  // Seed 002: the exit is the nearest hit among the faces other than the entry face.
  double exit_of(const CellId& c, Point3 o, Vec3 d, double t_in, int entry, int& exit_face) const {
    return grid_.cell_exit(c.block, c.i, c.j, c.k, o, d, t_in + 1e-12 * scale_, entry, exit_face);
  }

  // Emission-absorption over [t0, t1] inside one cell, midpoint samples.
  void integrate(const CellId& c, Point3 o, Vec3 d, double t0, double t1, double& transmittance, Rgb& radiance) const {
    if (grid_.cell_class(c.block, c.i, c.j, c.k) != 2) return;  // holes and fringe cells: another block's
    const double len = t1 - t0;
    const int steps = opt_.max_step > 0 ? std::max(1, int(std::ceil(len / opt_.max_step))) : 1;
    const double dt = len / steps;
    // per_cell: the whole crossing counts as cell_length, shared among the samples.
    const double path = opt_.attenuation == CellAttenuation::per_cell ? cell_length_ / steps : dt;
    const CurvilinearBlock& B = grid_.blocks()[std::size_t(c.block)];
    const std::vector<float>& values = opt_.node_values[std::size_t(c.block)];
    double node[8];
    for (int n = 0; n < 8; ++n) node[n] = values[B.index(c.i + (n & 1), c.j + ((n >> 1) & 1), c.k + ((n >> 2) & 1))];
    for (int s = 0; s < steps && transmittance > 1e-4; ++s) {
      const Point3 p = o + d * (t0 + (s + 0.5) * dt);
      double r, u, w;
      grid_.cell_coordinates(c.block, c.i, c.j, c.k, p, r, u, w);
      r = std::clamp(r, 0.0, 1.0), u = std::clamp(u, 0.0, 1.0), w = std::clamp(w, 0.0, 1.0);
      double value = 0;
      for (int n = 0; n < 8; ++n) value += (n & 1 ? r : 1 - r) * (n & 2 ? u : 1 - u) * (n & 4 ? w : 1 - w) * node[n];
      double opacity;
      Rgb emitted;
      opt_.desc.transfer.evaluate(opt_.desc.normalized(value), opacity, emitted);
      emit_and_absorb(opt_.desc, opacity, emitted, path, transmittance, radiance);
    }
  }

  struct BoundaryFace {
    CellId cell;
    int face;
  };

  // Every face on a block's outside, two triangles each, in one Embree scene.
  void build_boundary() {
    device_ = rtcNewDevice(nullptr);
    if (!device_) throw RunError("Embree: cannot create a device");
    scene_ = rtcNewScene(device_);
    std::vector<float> vertices;
    std::vector<unsigned> triangles;
    for (std::size_t b = 0; b < grid_.blocks().size(); ++b) {
      const GridDims g = grid_.blocks()[b].dims;
      const int cells[3] = {g.nx - 1, g.ny - 1, g.nz - 1};
      for (int k = 0; k < cells[2]; ++k)
        for (int j = 0; j < cells[1]; ++j)
          for (int i = 0; i < cells[0]; ++i) {
            const int idx[3] = {i, j, k};
            for (int f = 0; f < 6; ++f) {
              if (idx[face_axis(f)] != (face_side(f) ? cells[face_axis(f)] - 1 : 0)) continue;
              const CellId c{int(b), i, j, k};
              const auto corner = grid_.corners(c.block, i, j, k);
              const auto base = unsigned(vertices.size() / 3);
              // Float copies: Embree only finds the cell, the walk is exact.
              for (int q = 0; q < 4; ++q) {
                const Point3 p = corner[std::size_t(CurvilinearGrid::face_corners[f][q])];
                vertices.insert(vertices.end(), {float(p.x), float(p.y), float(p.z)});
              }
              triangles.insert(triangles.end(), {base, base + 1, base + 2, base, base + 2, base + 3});
              boundary_.push_back({c, f});
            }
          }
    }
    RTCGeometry geom = rtcNewGeometry(device_, RTC_GEOMETRY_TYPE_TRIANGLE);
    auto* v = static_cast<float*>(rtcSetNewGeometryBuffer(geom, RTC_BUFFER_TYPE_VERTEX, 0, RTC_FORMAT_FLOAT3,
                                                          3 * sizeof(float), vertices.size() / 3));
    std::copy(vertices.begin(), vertices.end(), v);
    auto* t = static_cast<unsigned*>(rtcSetNewGeometryBuffer(geom, RTC_BUFFER_TYPE_INDEX, 0, RTC_FORMAT_UINT3,
                                                             3 * sizeof(unsigned), triangles.size() / 3));
    std::copy(triangles.begin(), triangles.end(), t);
    rtcCommitGeometry(geom);
    rtcAttachGeometry(scene_, geom);
    rtcReleaseGeometry(geom);
    rtcCommitScene(scene_);
  }

  const CurvilinearGrid& grid_;
  const CurvilinearVolumeOptions& opt_;
  double scale_ = 1, cell_length_ = 1;
  RTCDevice device_ = nullptr;
  RTCScene scene_ = nullptr;
  std::vector<BoundaryFace> boundary_;
};

}  // namespace

Image render_curvilinear_volume(const CurvilinearGrid& grid, const CurvilinearVolumeOptions& options,
                                const CameraDesc& camera_desc, int width, int height, CurvilinearVolumeStats* stats) {
  if (width < 1 || height < 1) throw UsageError("curvilinear volume: the image needs at least one pixel");
  const Walker walker(grid, options);
  const Camera camera(camera_desc, width, height);
  const int aa = std::max(1, int(std::floor(std::sqrt(double(std::max(options.samples, 1))))));
  Image image(width, height);
  std::vector<CurvilinearVolumeStats> row_stats(static_cast<std::size_t>(height));
  tbb::parallel_for(0, height, [&](int y) {
    CurvilinearVolumeStats& s = row_stats[std::size_t(y)];
    for (int x = 0; x < width; ++x) {
      Rgb sum{0, 0, 0};
      for (int sy = 0; sy < aa; ++sy)
        for (int sx = 0; sx < aa; ++sx) {
          const CameraRay ray = camera.ray(x + (sx + 0.5) / aa, y + (sy + 0.5) / aa);
          const Rgb c = walker.trace(ray.origin, ray.direction, s);
          ++s.rays;
          for (int k = 0; k < 3; ++k) sum[k] += c[k];
        }
      float* px = image.pixel(x, y);
      for (int k = 0; k < 3; ++k) px[k] = float(sum[k] / (aa * aa));
      px[3] = 1.0f;
    }
  });
  if (stats) {
    *stats = {};
    for (const auto& s : row_stats)
      stats->rays += s.rays, stats->cells_crossed += s.cells_crossed, stats->reentries += s.reentries, stats->lost += s.lost;
  }
  return image;
}

}  // namespace flowscene

// The reference's deferred appearance for trace volumes (seed 003, sec. 3.3.5-3.6):
// at each ray-march sample the trace tuple is fetched from the nearest voxel (the
// voxelizer fills a one-voxel shell around the lines, volume/trace_volume.h) and
// alpha trilinearly, the appearance texture is looked up with the tuple, and the
// depth cue, speed transfer and clip planes of the manifest's TraceVolumeDesc
// give the sample's opacity and colour (scene/manifest.h has the formula).
// Only the manifest and the texture decide the look: the grids are read as they are.
#pragma once

#include "render/dense_volume.h"
#include "render/emission_absorption.h"
#include "render/image.h"
#include "scene/manifest.h"

#include <cstddef>
#include <cstdint>
#include <cstring>
#include <filesystem>
#include <string>
#include <vector>

namespace flowscene {

class TraceVolumeMarcher {
 public:
  // Loads the grids and the texture; throws InputError naming the file and grid.
  TraceVolumeMarcher(const std::filesystem::path& manifest_dir, const TraceVolumeDesc& desc);

  // Attenuates `transmittance` by the volume along o + t d for t in [0, t_max), as
  // a Ray does but emitting nothing and reading no colour: what a shadow ray
  // towards a sun keeps (Blender's and POV-Ray's trace volumes absorb the sun's
  // light too). step_voxels as for Ray; d is a unit vector.
  void attenuate(Point3 o, Vec3 d, double t_max, double step_voxels, double& transmittance) const;

  TraceVolumeMarcher(TraceVolumeMarcher&&) noexcept = default;
  TraceVolumeMarcher& operator=(TraceVolumeMarcher&&) noexcept = default;
  // The looks' halves point into the marcher's arrays and grids: a copy would read the original's.
  TraceVolumeMarcher(const TraceVolumeMarcher&) = delete;
  TraceVolumeMarcher& operator=(const TraceVolumeMarcher&) = delete;

  // What a sample's nearest voxel decides of its look (the manifest's formula): the
  // texture's opacity, after the speed transfer, and the colour after the depth
  // cue; eye: unit vector towards the eye. A sample's opacity is its trilinear
  // alpha times this one, or 0 behind a clip plane.
  struct VoxelLook {
    double opacity = 0;
    Rgb colour{0, 0, 0};
  };
  // With `colour` false only the opacity is computed (shadow rays).
  VoxelLook look_at(const LeafIndex& at, Vec3 eye, bool colour) const;
  // Where look_at finds voxel ijk (the grids' index space) of the volume's box.
  LeafIndex where(int i, int j, int k) const { return layout_.where(i, j, k); }

  const Bounds3& world_box() const { return box_; }

  // One camera ray's march through the volume, in pieces: a ray that crosses
  // other volumes too takes their steps in depth order (the raycaster). advance()
  // adds the volume's emission along o + t d for t in [0, t_max) to `radiance`,
  // attenuated by and attenuating `transmittance`. step_voxels > 0 overrides the
  // manifest's step. d is a unit vector.
  class Ray {
   public:
    Ray(const TraceVolumeMarcher& volume, Point3 o, Vec3 d, double t_max, double step_voxels);
    // Where the next step starts (infinity when none is left).
    double next_t() const { return cursor_.next_t(); }
    // Takes the steps that start before t_limit, and at least the next one.
    void advance(double t_limit, double& transmittance, Rgb& radiance);

   private:
    friend class TraceVolumeMarcher;
    const TraceVolumeMarcher* volume_;
    Point3 o_;
    Vec3 d_, eye_;
    DenseVolume::MarchCursor cursor_;
    int last_[3] = {-1, -1, -1};  // the nearest voxel whose look look_ holds
    VoxelLook look_;
  };

 private:
  // Ray::advance() and attenuate(): with `shadow` the looks' colours are not read
  // and nothing is emitted, so the transmittance is a Ray's to the bit.
  template <bool shadow>
  void take(Ray& ray, double t_limit, double& transmittance, Rgb& radiance) const;

  // The part of every voxel's look that no view changes: the texture at its tuple
  // (opacity after the speed transfer, colour before the depth cue), each channel in
  // 16 bits over the texture's range of it (rounding: at most 1/131070 of the range).
  // Worked out for all voxels at load, leaf by leaf: a 512^2 frame of a 256^3 volume
  // reads a look 13.4 M times for its 16.8 M voxels, and reading the tuple, then the
  // texels, at a sample waited on two dependent cache misses, half the render's time.
  struct PackedLook {
    std::uint16_t q[4];  // red, green, blue, opacity
  };
  struct LookRange {
    double lo[4], step[4];  // channel c = lo[c] + q[c] step[c]
  };
  void bake_looks(const std::string& texture_path, const Image& texture, const openvdb::FloatGrid::Ptr& id_grid,
                  const openvdb::FloatGrid::Ptr& param_grid, const LeafTable<openvdb::FloatGrid>& id,
                  const LeafTable<openvdb::FloatGrid>& param, const LeafTable<openvdb::FloatGrid>& id2,
                  const LeafTable<openvdb::FloatGrid>& speed);
  // A voxel's look before any depth cue: its packed look decoded (the colour only
  // where it shows and is asked for).
  VoxelLook plain_look(const LeafIndex& n, bool colour_too) const {
    const PackedLook p = packed_look(n);
    VoxelLook look;
    look.opacity = p.q[3] * range_.step[3];  // the opacity's range starts at 0
    // A transparent look shows nothing: its colour is never read (the strokes'
    // tails are 44 % of that look's samples).
    if (look.opacity > 0 && colour_too)
      look.colour = {range_.lo[0] + p.q[0] * range_.step[0], range_.lo[1] + p.q[1] * range_.step[1],
                     range_.lo[2] + p.q[2] * range_.step[2]};
    return look;
  }
  PackedLook packed_look(const LeafIndex& n) const {
    PackedLook p;
    std::memcpy(&p, look_halves_[2 * n.block + (n.offset >> 8)] + sizeof(PackedLook) * (n.offset & 255), sizeof p);
    return p;
  }
  TraceVolumeDesc desc_;
  DenseVolume alpha_;                          // trilinear coverage and the empty-block flags
  openvdb::Coord box_min_;                     // index of alpha_'s dense voxel (0, 0, 0)
  BlockLayout layout_;                         // the blocks of the looks and the normals
  BlockPlaces places_;                         // layout_.where of alpha_'s dense voxels
  // Per block, its looks in two halves of 256 (leaf offsets below and from 256, z
  // fastest). A block that the trace_id and trace_param grids both hold in leaves
  // keeps its halves in those leaves' buffers, 2 KiB each, which hold no tuple
  // after the bake: fresh memory is slow to fault in (134 MB of looks for a 256^3
  // volume took 0.14 s), the grids' pages are already there.
  std::vector<const std::byte*> look_halves_;
  openvdb::FloatGrid::Ptr look_storage_[2];    // the trace_id and trace_param grids
  std::vector<std::vector<PackedLook>> own_looks_;  // blocks not in both grids' leaves (uniform ones shared)
  LookRange range_;
  LeafTable<openvdb::Vec3SGrid> normal_;       // empty unless a depth cue reads it
  OpacityStepTable full_step_;                 // the manifest step's exp, tabulated
  Bounds3 box_;
};

}  // namespace flowscene

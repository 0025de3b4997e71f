// The trace volume (seed 003, sec. 3.3.2-3.3.4): thick streamlines voxelized into
// sparse OpenVDB grids of trace tuples, looked up later through an appearance
// texture, so a new look never needs the field traced again.
//
// Grids (float unless noted), on one lattice; alpha is active where it is above 0,
// the others there and in a one-voxel shell around it (below):
//   trace_id     stripe and place across the line, u of the appearance texture
//   trace_id2    place across the line's other axis (3D tuples), w
//   trace_param  arc length wrapped to [0, 1) per segment length L, v
//   alpha        coverage times ar * al (fig 3.12)
//   normal       Vec3: the voxel minus the closest medial point, or the L-T normal
//   speed        the medial line's speed (field units), for the opacity transfer
//
// Voxelization is direct and exact, not the thesis's slice sweep: every voxel
// centre within R + voxel/2 of a medial segment takes the tuple of the closest
// point of the closest line (nearest-voxel semantics: one line per voxel, no
// blended identifiers), which is the tuple the satellite strip through that point
// carries (shape/thick_line.h) in the limit of a dense mask. No strip can leave a
// hole, whatever its direction. Voxels next to covered ones (their 26
// neighbourhood) hold the tuple of the nearest line among their neighbours', so a
// renderer fetching the nearest voxel's tuple where trilinear alpha is still
// above 0 finds that line's tuple, never the background. Alpha is the voxel's coverage by the line's
// cylinder (a linear ramp one voxel wide about R and about each flat end cap)
// times ar and al, so the alpha-weighted volume of a line is pi R^2 length.
//
// Deterministic: each voxel keeps the line with the least (distance, segment
// index), an order-free minimum; leaves are assembled in a fixed order.
#pragma once

#include "shape/thick_line.h"
#include "trace/curve_set.h"
#include "util/progress.h"
#include "volume/voxel_lattice.h"

#include <openvdb/openvdb.h>

namespace flowscene {

// Which optional grids to make (the plan leaves out what no look reads).
struct TraceVolumeGrids {
  bool trace_id2 = false;  // 3D appearance textures
  bool normal = false;     // lighting, silhouette, tone shading
  bool speed = false;      // the opacity transfer on speed
};

struct TraceVolume {
  openvdb::FloatGrid::Ptr trace_id, trace_id2, trace_param, alpha, speed;
  openvdb::Vec3SGrid::Ptr normal;
  double max_speed = 0;  // over the lines' points
  long long active_voxels = 0;  // voxels with alpha > 0
  long long segments = 0;       // chords voxelized after simplifying the lines
  double voxel = 0;

  openvdb::GridPtrVec grids() const;  // the grids made, in a fixed order
};

// The tuples of trace_id's active box (padded by one voxel) as 2D tiles, one
// per z slice (scene/manifest.h, TraceVolumeDesc::atlas): for renderers that can
// fetch an image's nearest texel but not a volume grid's nearest voxel.
struct TupleAtlas {
  int nx = 0, ny = 0, nz = 0, columns = 0, rows = 0;
  Point3 origin;      // world centre of the box's voxel (0, 0, 0)
  double voxel = 0;
  std::vector<float> tuples;   // RGBA per texel: trace_id, trace_param, trace_id2 (0.5), speed / max (0)
  std::vector<float> normals;  // RGB per texel; empty without a normal grid
  int width() const { return columns * nx; }
  int height() const { return rows * ny; }
};
TupleAtlas make_tuple_atlas(const TraceVolume& volume);

// Throws UsageError for lattices above 2^28 voxels (the winner buffer is 8 bytes
// per voxel) or a radius below 1e-6 voxel.
TraceVolume voxelize_trace_volume(const CurveSet& medial, const ThickLineParams& params, const VoxelLattice& lattice,
                                  const TraceVolumeGrids& which, const ProgressCallback& progress = {});

}  // namespace flowscene

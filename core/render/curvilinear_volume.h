// Direct volume rendering on the curvilinear grid itself, without resampling
// (Uselton 1991, seed 002, "Description of method"): a ray enters the grid through
// a boundary face, and each next cell is the one across the nearest of the remaining
// faces of the cell it is in; on a grid-boundary face it has left the grid, and a
// second search checks whether it re-enters (a concave grid, or another block).
//
// Faces are the cells' bilinear patches, intersected exactly (CurvilinearGrid::
// face_hits), so the two cells sharing a face see the same surface and a ray never
// falls through a crack. Inside a cell the value is the trilinear blend of
// its nodes at the parametric point of each sample (Newton, CurvilinearGrid).
//
// Two attenuation models (seed 002, "Additional Implementation Details"):
//   by_distance  exponential attenuation along the path, the manifest's emission-
//                absorption model (the reference caster's own);
//   per_cell     every cell weighs the same whatever its size: a crossing counts as
//                a path of `cell_length`, so the small cells a CFD grid puts where
//                things happen are not made faint by their size.
// This is the yardstick for the resampled OpenVDB grids Blender and POV-Ray draw.
#pragma once

#include "field/curvilinear_grid.h"
#include "render/image.h"
#include "scene/manifest.h"

#include <vector>

namespace flowscene {

enum class CellAttenuation { by_distance, per_cell };

struct CurvilinearVolumeOptions {
  // One value per node of each block (block-major, node order as in the block).
  std::vector<std::vector<float>> node_values;
  VolumeDesc desc;  // value range, transfer table, emission and absorption per world unit
  CellAttenuation attenuation = CellAttenuation::by_distance;
  double cell_length = 0;  // per_cell: the path one crossing counts as (0: the grid's typical cell size)
  double max_step = 0;     // longest sample spacing inside a cell, world units (0: one sample per cell)
  Rgb background{0, 0, 0};
  int samples = 1;  // per pixel, on a square sub-pixel grid (rounded down to a square)
};

struct CurvilinearVolumeStats {
  long long rays = 0, cells_crossed = 0, reentries = 0, lost = 0;  // lost: rays whose walk found no exit face
};

Image render_curvilinear_volume(const CurvilinearGrid& grid, const CurvilinearVolumeOptions& options,
                                const CameraDesc& camera, int width, int height,
                                CurvilinearVolumeStats* stats = nullptr);

}  // namespace flowscene

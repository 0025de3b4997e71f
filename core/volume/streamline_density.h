// Density volumes from streamlines: the lines splatted onto the voxel lattice.
//
//  - line_density: curve length per unit volume (world units^-2). Each curve is
//    resampled at spacing <= min(r/4, voxel/2); every sample carries its length
//    and spreads it with the Wendland C2 kernel of radius r, renormalized over the
//    voxels it reaches, so the volume integral sum(value) * voxel^3 equals the
//    curves' length inside the lattice exactly.
//  - tube_occupancy: 1 where the voxel centre lies within r of a curve (distance
//    to its segments), else 0: the volume the tubes of radius r fill.
//
// Parallel over z-slabs, each voxel written by one task with contributions added
// in curve order: the same bytes for any thread count.
#pragma once

#include "trace/curve_set.h"
#include "volume/voxel_lattice.h"

#include <string>
#include <vector>

namespace flowscene {

enum class SplatMode { line_density, tube_occupancy };

// One value per lattice voxel (x fastest). radius > 0, world units.
std::vector<float> splat_streamlines(const CurveSet& curves, const VoxelLattice& lattice, double radius,
                                     SplatMode mode);

// The Wendland C2 kernel in 3D, 21/(2 pi r^3) (1 - q)^4 (1 + 4q) for q = d/r < 1:
// smooth, compact, integrating to 1 over space.
double wendland_c2(double d, double r);

}  // namespace flowscene

// The grid an isosurface look exports: a scalar on the voxel lattice, stored only
// where the surface can pass.
//
// The surface is where the trilinear interpolant of the lattice values equals the
// level; "inside" is above it. Voxels inside are stored together with every voxel
// within two of one (per axis), and all others read the background, a value below
// the level. Every lattice cell that the surface crosses has an inside corner, so
// all eight of its corners are stored: the sparse grid's trilinear surface is the
// dense lattice's, exactly; and so are the samples one voxel either side of it
// that the renderers' gradient normals read. No cell far from it is kept.
// Voxels where the quantity is not valid (outside the field) count as outside.
#pragma once

#include "volume/voxel_lattice.h"

#include <string>
#include <vector>

namespace flowscene {

struct IsosurfaceGrid {
  openvdb::FloatGrid::Ptr grid;
  double level = 0;
  float background = 0;      // below the level
  long long inside_voxels = 0, stored_voxels = 0;
};

// valid: one flag per voxel (1 where values[n] is the quantity). Throws UsageError
// when no voxel lies on either side of the level (the surface would be empty).
IsosurfaceGrid make_isosurface_grid(const VoxelLattice& lattice, const std::vector<float>& values,
                                    const std::vector<unsigned char>& valid, double level, const std::string& name);

}  // namespace flowscene

// How much a field loses on its way onto a voxel lattice: the exported OpenVDB
// grids are uniform, so a curvilinear field reaches Blender and POV-Ray resampled.
// The error is measured where the source has its own detail, at the centres of the
// curvilinear cells (small cells are small because something happens there, seed
// 002), comparing the lattice's trilinear interpolant with the quantity evaluated
// on the curvilinear grid itself.
#pragma once

#include "field/curvilinear_grid.h"
#include "volume/voxel_lattice.h"

#include <functional>
#include <optional>
#include <vector>

namespace flowscene {

struct ResamplingError {
  double max_abs = 0;      // largest |lattice - exact| over the test points
  double rms = 0;          // root mean square of the same
  double value_range = 0;  // max - min of the exact values, to read the others against
  long long points = 0;    // test points compared (cells inside the lattice with valid values)
};

// The trilinear interpolant of lattice values at p (centres outside the lattice
// clamp to its edge, as the renderers read it); nullopt where one of the eight
// voxels is not valid.
std::optional<double> lattice_value(const VoxelLattice& lattice, const std::vector<float>& values,
                                    const std::vector<unsigned char>& valid, Point3 p);

// Compares lattice values with exact(p) at the centres of up to max_points cells of
// grid (every cell when it has fewer, else an even stride through them).
ResamplingError measure_resampling_error(const CurvilinearGrid& grid, const VoxelLattice& lattice,
                                         const std::vector<float>& values, const std::vector<unsigned char>& valid,
                                         const std::function<std::optional<double>(Point3)>& exact,
                                         std::size_t max_points = 20000);

}  // namespace flowscene

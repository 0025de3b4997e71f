// The voxel lattice every field volume is computed on, and the step from dense
// values on it to a sparse OpenVDB grid.
//
// Voxel (i, j, k) has its centre at origin + (i, j, k) * voxel; the lattice covers
// a box with centres at bounds.min + (i + 1/2) * voxel, so voxels never straddle
// the domain boundary. Values are stored x fastest: index i + nx * (j + ny * k).
// Volumes are computed dense (each voxel written once by exactly one task, so any
// thread count gives the same values) and made sparse in a fixed order.
#pragma once

#include "util/vec3.h"

#include <openvdb/openvdb.h>

#include <algorithm>
#include <cstddef>
#include <functional>
#include <string>
#include <vector>

namespace flowscene {

struct VoxelLattice {
  Point3 origin;      // world position of voxel (0, 0, 0)'s centre
  double voxel = 1;   // edge length, world units
  int nx = 0, ny = 0, nz = 0;

  // The lattice of voxels of edge `voxel` that fits inside `box` (at least one
  // voxel per axis). Throws UsageError beyond 1024^3 voxels, for voxel <= 0, or
  // when bytes_per_voxel (what the caller's dense arrays and a full sparse grid
  // take for each voxel) times the voxels exceeds what this process may
  // allocate: failing part way would be worse, as OpenVDB's trees end the
  // process when memory runs out while they are torn down. 0 checks nothing
  // (a caller whose memory does not grow with the lattice).
  static VoxelLattice covering(const Bounds3& box, double voxel, const std::string& what, double bytes_per_voxel);

  std::size_t count() const { return std::size_t(nx) * std::size_t(ny) * std::size_t(nz); }
  std::size_t index(int i, int j, int k) const {
    return std::size_t(i) + std::size_t(nx) * (std::size_t(j) + std::size_t(ny) * std::size_t(k));
  }
  Point3 centre(int i, int j, int k) const {
    return {origin.x + i * voxel, origin.y + j * voxel, origin.z + k * voxel};
  }
  // The OpenVDB transform that puts index (i, j, k) at centre(i, j, k).
  openvdb::math::Transform::Ptr transform() const;
};

// About what a full sparse grid takes per voxel: a leaf's 512 values, its masks
// and its bookkeeping (OpenVDB's LeafNode<float, 3>: 2.1 kB for 512 floats).
inline constexpr double sparse_float_bytes = 4.3, sparse_vec3_bytes = 12.3;
// The most a float volume holds per voxel: while it is built, its dense arrays
// (dense_bytes) and its sparse grid; once they are freed, the grid and what its
// export adds (the POV-Ray writer reads the .vdb back, a second sparse grid, and
// fills a df3 of up to 4 bytes a voxel).
constexpr double float_volume_bytes(double dense_bytes) {
  return std::max(dense_bytes + sparse_float_bytes, 2 * sparse_float_bytes + 4);
}

// A sparse FloatGrid (fog volume) from dense lattice values: voxel n becomes
// active when keep(n, value) says so, the rest stay background 0 (they change no
// image). The threshold form keeps |value| > threshold.
openvdb::FloatGrid::Ptr sparse_float_grid(const VoxelLattice& lattice, const std::vector<float>& values,
                                          const std::string& name,
                                          const std::function<bool(std::size_t, float)>& keep);
openvdb::FloatGrid::Ptr sparse_float_grid(const VoxelLattice& lattice, const std::vector<float>& values,
                                          const std::string& name, float threshold);

// A sparse FloatGrid of a scalar whose inactive voxels read `background` (not a
// fog volume: isosurfaces, volume/isosurface_volume.h).
openvdb::FloatGrid::Ptr sparse_level_grid(const VoxelLattice& lattice, const std::vector<float>& values,
                                          const std::string& name, float background,
                                          const std::function<bool(std::size_t)>& keep);

// A sparse Vec3SGrid, active where `keep` (one flag per voxel) is nonzero.
openvdb::Vec3SGrid::Ptr sparse_vec3_grid(const VoxelLattice& lattice, const std::vector<openvdb::Vec3s>& values,
                                         const std::vector<unsigned char>& keep, const std::string& name);

}  // namespace flowscene

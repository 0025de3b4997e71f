#include "volume/voxel_lattice.h"

#include "io/reader_support.h"
#include "util/errors.h"
#include "util/format_number.h"

#include <algorithm>
#include <cmath>

namespace flowscene {

VoxelLattice VoxelLattice::covering(const Bounds3& box, double voxel, const std::string& what,
                                    double bytes_per_voxel) {
  if (!(voxel > 0) || !std::isfinite(voxel)) throw UsageError(what + ": voxel_size must be positive");
  const Vec3 e = box.extent();
  VoxelLattice l;
  l.voxel = voxel;
  const double n[3] = {std::floor(e.x / voxel), std::floor(e.y / voxel), std::floor(e.z / voxel)};
  if (std::max(n[0], 1.0) * std::max(n[1], 1.0) * std::max(n[2], 1.0) > 1024.0 * 1024.0 * 1024.0) {
    std::string message = what + ": voxel_size ";
    append_general(message, voxel, 6);  // %g: std::to_string wrote 1e-7 as 0.000000
    throw UsageError(message + " gives more than 1024^3 voxels");
  }
  l.nx = std::max(1, int(n[0])), l.ny = std::max(1, int(n[1])), l.nz = std::max(1, int(n[2]));
  if (const std::string shortfall = io::memory_shortfall(double(l.count()) * bytes_per_voxel); !shortfall.empty()) {
    std::string message = what + ": voxel_size ";
    append_general(message, voxel, 6);
    throw UsageError(message + " gives " + std::to_string(l.nx) + "x" + std::to_string(l.ny) + "x" +
                     std::to_string(l.nz) + " voxels, which need about " + shortfall + "; use a larger voxel_size");
  }
  l.origin = box.min + Vec3{0.5 * voxel, 0.5 * voxel, 0.5 * voxel};
  return l;
}

openvdb::math::Transform::Ptr VoxelLattice::transform() const {
  auto xform = openvdb::math::Transform::createLinearTransform(voxel);
  xform->postTranslate(openvdb::Vec3d(origin.x, origin.y, origin.z));
  return xform;
}

namespace {
// Voxel n of the lattice becomes active with values[n] when keep(n): written in a
// fixed order, so the tree does not depend on how values were computed.
template <typename GridT, typename Keep>
typename GridT::Ptr sparse_grid(const VoxelLattice& lattice, const std::vector<typename GridT::ValueType>& values,
                                const std::string& name, const Keep& keep,
                                typename GridT::ValueType background = typename GridT::ValueType(0)) {
  openvdb::initialize();
  auto grid = GridT::create(background);
  grid->setName(name);
  grid->setTransform(lattice.transform());
  auto acc = grid->getAccessor();
  for (int k = 0; k < lattice.nz; ++k)
    for (int j = 0; j < lattice.ny; ++j)
      for (int i = 0; i < lattice.nx; ++i) {
        const std::size_t n = lattice.index(i, j, k);
        if (keep(n)) acc.setValue(openvdb::Coord(i, j, k), values[n]);
      }
  return grid;
}
}  // namespace

openvdb::FloatGrid::Ptr sparse_float_grid(const VoxelLattice& lattice, const std::vector<float>& values,
                                          const std::string& name,
                                          const std::function<bool(std::size_t, float)>& keep) {
  auto grid = sparse_grid<openvdb::FloatGrid>(lattice, values, name, [&](std::size_t n) { return keep(n, values[n]); });
  grid->setGridClass(openvdb::GRID_FOG_VOLUME);
  return grid;
}

openvdb::FloatGrid::Ptr sparse_float_grid(const VoxelLattice& lattice, const std::vector<float>& values,
                                          const std::string& name, float threshold) {
  return sparse_float_grid(lattice, values, name, [threshold](std::size_t, float v) { return std::fabs(v) > threshold; });
}

openvdb::FloatGrid::Ptr sparse_level_grid(const VoxelLattice& lattice, const std::vector<float>& values,
                                          const std::string& name, float background,
                                          const std::function<bool(std::size_t)>& keep) {
  auto grid = sparse_grid<openvdb::FloatGrid>(lattice, values, name, keep, background);
  grid->setGridClass(openvdb::GRID_UNKNOWN);
  return grid;
}

openvdb::Vec3SGrid::Ptr sparse_vec3_grid(const VoxelLattice& lattice, const std::vector<openvdb::Vec3s>& values,
                                         const std::vector<unsigned char>& keep, const std::string& name) {
  return sparse_grid<openvdb::Vec3SGrid>(lattice, values, name, [&](std::size_t n) { return keep[n] != 0; });
}

}  // namespace flowscene

#include "volume/speed_density.h"

#include "volume/voxel_lattice.h"

#include <tbb/parallel_for.h>

#include <algorithm>
#include <cmath>
#include <vector>

namespace flowscene {

openvdb::FloatGrid::Ptr make_speed_density(const Field& field, const SpeedDensityParams& params) {
  // Dense speeds, then the grid (voxel_lattice.h).
  const VoxelLattice lattice =
      VoxelLattice::covering(field.bounds(), params.voxel_size, "density volume", float_volume_bytes(4));
  // Dense speed samples first (parallel over z-slices, each voxel written once), then
  // the sparse grid in a fixed order: the result does not depend on thread count.
  std::vector<float> value(lattice.count());
  tbb::parallel_for(0, lattice.nz, [&](int k) {
    for (int j = 0; j < lattice.ny; ++j)
      for (int i = 0; i < lattice.nx; ++i) {
        Sample s = field.sample(lattice.centre(i, j, k));
        value[lattice.index(i, j, k)] = s.status == SampleStatus::ok ? float(length(s.v)) : 0.0f;
      }
  });
  float max_speed = 0;
  for (float s : value) max_speed = std::max(max_speed, s);
  const double low = params.low;
  for (float& v : value)
    v = max_speed > 0 ? float(std::clamp((v / max_speed - low) / (1.0 - low), 0.0, 1.0)) : 0.0f;
  return sparse_float_grid(lattice, value, "density", 0.0f);
}

}  // namespace flowscene

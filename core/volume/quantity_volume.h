// A derived quantity (field/derived_quantities.h) sampled at the voxel centres of
// a lattice: the input of scalar volume looks and of `flowscene histogram`.
#pragma once

#include "field/derived_quantities.h"
#include "util/progress.h"
#include "volume/voxel_lattice.h"

#include <optional>
#include <vector>

namespace flowscene {

struct QuantityVolume {
  Quantity quantity = Quantity::speed;
  VoxelLattice lattice;
  std::vector<float> value;           // per voxel, x fastest; 0 where not valid
  std::vector<unsigned char> valid;   // 1 where the quantity could be evaluated
  double min = 0, max = 0;            // over valid voxels (0, 0 when none)
  Vec3 free_stream;                   // the one used (perturbation_speed)
};

// Parallel over z-slices, each voxel written by one task: the same values for any
// thread count. free_stream: for perturbation_speed; estimated when absent.
// bytes_per_voxel: what the values take (value and flag) and whatever the caller
// makes of them; the lattice is refused when that outgrows memory
// (VoxelLattice::covering).
inline constexpr double quantity_bytes_per_voxel = 4 + 1;
QuantityVolume sample_quantity_volume(const Field& field, Quantity q, double voxel_size,
                                      std::optional<Vec3> free_stream = std::nullopt,
                                      const ProgressCallback& progress = {},
                                      double bytes_per_voxel = quantity_bytes_per_voxel);

struct Histogram {
  double lo = 0, hi = 0;             // range the bins cover
  std::vector<long long> counts;     // equal-width bins over [lo, hi]
  long long samples = 0;             // valid voxels counted
};

// Histogram of the valid voxels over [min, max] (bins >= 1).
Histogram histogram_of(const QuantityVolume& volume, int bins);

}  // namespace flowscene

// A sparse density volume from the field's speed, as an OpenVDB FloatGrid.
//
// d = clamp((|v| / max|v| - low) / (1 - low), 0, 1) at each voxel centre; voxels
// with d = 0 stay inactive (background 0), so slow regions cost nothing to store
// or render. Voxel centres sit at bounds.min + (i + 1/2) * voxel_size.
#pragma once

#include "field/field.h"

#include <openvdb/openvdb.h>

namespace flowscene {

struct SpeedDensityParams {
  double voxel_size = 1.0 / 64;  // world units
  double low = 0.3;              // fraction of max speed mapped to d = 0, in [0, 1)
};

// Grid named "density", class fog volume. Deterministic for any thread count.
openvdb::FloatGrid::Ptr make_speed_density(const Field& field, const SpeedDensityParams& params);

}  // namespace flowscene

// Volume line integral convolution (LIC): a scalar volume in which noise is smeared
// along the field's streamlines, so that its texture shows the flow everywhere.
//
// The method is seed 000's: from a voxel centre (eq. 1) the local streamline steps
// along the field direction to the nearest face of the voxel it is in, forward
// (eq. 2) and backward (eq. 3), up to L voxels of arc length each way; the voxel's
// value is the kernel-weighted sum of the input noise along it over the summed
// weights (eq. 4). The cells are the voxels of the output lattice, so each step stays
// inside one voxel and carries that voxel's noise; its weight is the kernel's
// integral over the step's arc-length interval.
//
// Fast LIC (Stalling & Hege 1995): streamlines are traced long and reused. Every
// voxel a streamline crosses gets the convolution centred on the crossing's point
// nearest the voxel centre, from a window sliding along that one streamline (running
// sums, O(1) per crossing for box and Hann). A voxel's value is the average over the
// crossings, weighted by their length and by how near the centre they pass; a voxel
// crossed enough is never a seed itself, and a seed's own value is exactly eq. 4.
// The lattice is cut into fixed bricks: a brick seeds only from its own voxels, in a
// fixed order, and writes only its own voxels (its streamlines run outside it to
// gather noise), so the result is byte-identical for any thread count.
//
// The significance mask (mask_low) drops slow voxels: they are no seeds and get no
// value (0), though streamlines still gather their noise.
#pragma once

#include "field/field.h"
#include "util/progress.h"
#include "volume/voxel_lattice.h"

#include <openvdb/openvdb.h>

#include <cstdint>
#include <vector>

namespace flowscene {

enum class LicKernel { box, hann, custom };
enum class LicNoise { white, sparse, multi_frequency };

struct LicParams {
  double voxel_size = 1.0 / 64;   // world units; lattice = VoxelLattice::covering(field.bounds(), voxel_size, ...)
  double length_voxels = 20;      // L: the streamline runs L voxels forward and L backward from each voxel
  LicKernel kernel = LicKernel::hann;
  // kernel = custom: weights sampled uniformly over s in [-L, L] (>= 2 values), linearly interpolated
  std::vector<double> custom_weights;
  LicNoise noise = LicNoise::white;
  double spot_density = 0.05;     // sparse noise: fraction of voxels set to 1
  std::uint64_t seed = 1;         // noise RNG seed (noise is a hash of (i, j, k, seed): deterministic)
  double mask_low = -1;           // significance mask: keep voxels whose |v| / max|v| >= mask_low (< 0: keep all)
};

struct LicVolume {
  VoxelLattice lattice;
  std::vector<float> value;         // LIC value per voxel (x fastest), in [0, 1] for noise in [0, 1]; 0 where not kept
  std::vector<unsigned char> keep;  // 1 where the mask keeps the voxel
  long long streamlines = 0, voxel_visits = 0;  // work done (for reports/benchmarks)
};

// The LIC volume of the noise params describes. Throws UsageError for bad params.
// A kept voxel no streamline reaches (zero or invalid field at its centre) keeps its
// own noise: eq. 4 over a streamline of length 0.
LicVolume compute_volume_lic(const Field& field, const LicParams& params, const ProgressCallback& progress = {});

// The same with the input texture given: one value per voxel of the lattice above
// (x fastest). params.noise, spot_density and seed are not used.
LicVolume compute_volume_lic_with_noise(const Field& field, const LicParams& params, const std::vector<float>& noise,
                                        const ProgressCallback& progress = {});

// The input noise compute_volume_lic convolves, one value in [0, 1] per voxel:
//  - white: a uniform hash of (i, j, k, seed);
//  - sparse: 1 where that hash is below spot_density, else 0;
//  - multi_frequency (Kiu & Banks 1996): value noise of spot size 1, 2, 4 and 8
//    voxels (hashed lattice values, smoothstep-interpolated), blended by the speed
//    fraction |v| / max|v| at the voxel, so fast regions get larger spots and after
//    convolution longer, wider streaks. The larger spots are smoother, so lower in
//    contrast.
std::vector<float> make_lic_noise(const Field& field, const LicParams& params);

// The `lic` FloatGrid (fog volume on lic.lattice): only kept voxels are active, a kept
// voxel with value 0 included.
openvdb::FloatGrid::Ptr make_lic_grid(const LicVolume& lic);

}  // namespace flowscene

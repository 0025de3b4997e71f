// The reference ray caster: renders an exported scene by reading its files back.
//
// It reads manifest.json, the curve files and the .vdb volumes — never in-memory
// state — so it validates the exporters as well. Tubes are Embree round linear
// curves (cones between spheres, the shape POV-Ray's linear sphere_sweep draws);
// volumes are integrated by emission-absorption ray marching with trilinear
// sampling. Each pixel averages an n x n stratified grid of rays (box filter over
// the pixel, n = round(sqrt(samples)) capped at aa_max), so the result is
// deterministic and identical for any thread count.
#pragma once

#include "render/image.h"
#include "util/progress.h"

#include <algorithm>
#include <cmath>
#include <filesystem>

namespace flowscene {

// Rays per pixel side for a sample budget: n = round(sqrt(samples)) within [1, cap].
// The reference and POV-Ray's antialiasing (+AM1 +Rn) both use this n x n grid.
inline int pixel_grid_side(int samples, int cap = 4) {
  int n = int(std::lround(std::sqrt(double(samples))));
  return std::clamp(n, 1, std::max(1, cap));
}

struct ReferenceOptions {
  int width = 0, height = 0;  // 0: use the manifest's size
  int aa_max = 4;             // cap on rays per pixel side
  double step_voxels = 0;     // 0: use each volume's step from the manifest
};

struct ReferenceStats {
  double load_seconds = 0, build_seconds = 0, render_seconds = 0;
  long long rays = 0;
};

Image render_reference(const std::filesystem::path& manifest_file, const ReferenceOptions& options,
                       ReferenceStats* stats = nullptr, const ProgressCallback& progress = {});

}  // namespace flowscene

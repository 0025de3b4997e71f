#include "volume/quantity_volume.h"

#include "util/errors.h"

#include <tbb/parallel_for.h>

#include <algorithm>
#include <atomic>
#include <cmath>
#include <mutex>

namespace flowscene {

QuantityVolume sample_quantity_volume(const Field& field, Quantity q, double voxel_size, std::optional<Vec3> free_stream,
                                      const ProgressCallback& progress, double bytes_per_voxel) {
  require_quantity(field, q);
  QuantityVolume vol;
  vol.quantity = q;
  vol.lattice = VoxelLattice::covering(field.bounds(), voxel_size, std::string(to_string(q)) + " volume", bytes_per_voxel);
  vol.free_stream = free_stream ? *free_stream : (q == Quantity::perturbation_speed ? estimate_free_stream(field) : Vec3{});
  const VoxelLattice& l = vol.lattice;
  vol.value.assign(l.count(), 0.0f);
  vol.valid.assign(l.count(), 0);
  std::atomic<int> slices_done{0};
  std::mutex progress_mutex;
  tbb::parallel_for(0, l.nz, [&](int k) {
    for (int j = 0; j < l.ny; ++j)
      for (int i = 0; i < l.nx; ++i)
        if (auto v = evaluate_quantity(field, q, l.centre(i, j, k), vol.free_stream)) {
          vol.value[l.index(i, j, k)] = float(*v);
          vol.valid[l.index(i, j, k)] = 1;
        }
    const int done = ++slices_done;
    if (progress) {
      std::lock_guard lock(progress_mutex);
      progress(to_string(q), double(done) / l.nz);
    }
  });
  bool any = false;
  for (std::size_t n = 0; n < vol.value.size(); ++n)
    if (vol.valid[n]) {
      vol.min = any ? std::min(vol.min, double(vol.value[n])) : vol.value[n];
      vol.max = any ? std::max(vol.max, double(vol.value[n])) : vol.value[n];
      any = true;
    }
  return vol;
}

Histogram histogram_of(const QuantityVolume& volume, int bins) {
  if (bins < 1 || bins > 100000) throw UsageError("--bins must be in 1..100000");
  Histogram h;
  h.lo = volume.min, h.hi = volume.max;
  h.counts.assign(std::size_t(bins), 0);
  const double width = h.hi > h.lo ? (h.hi - h.lo) / bins : 1.0;
  for (std::size_t n = 0; n < volume.value.size(); ++n) {
    if (!volume.valid[n]) continue;
    const int b = std::clamp(int((volume.value[n] - h.lo) / width), 0, bins - 1);
    ++h.counts[std::size_t(b)];
    ++h.samples;
  }
  return h;
}

}  // namespace flowscene

// Volume LIC throughput: the 128^3 tornado on a 128^3 lattice, L = 20 voxels, white
// noise, Hann kernel; the volume-LIC issue's target is the whole volume in under 2 s
// on 2 cores.
#include "field/builtin_fields.h"
#include "volume/lic.h"

#include <benchmark/benchmark.h>

namespace flowscene {
namespace {

void BM_VolumeLic128(benchmark::State& state) {
  static const UniformGrid grid = make_builtin_field("tornado", {{"res", "128"}});
  LicParams p;
  p.voxel_size = 1.0 / 128;
  p.length_voxels = 20;
  p.noise = LicNoise::white;
  p.kernel = LicKernel::hann;
  long long voxels = 0, visits = 0, lines = 0;
  for (auto _ : state) {
    LicVolume lic = compute_volume_lic(grid, p);
    benchmark::DoNotOptimize(lic.value.data());
    voxels += (long long)lic.lattice.count();
    visits += lic.voxel_visits;
    lines += lic.streamlines;
  }
  state.counters["voxels_per_second"] = benchmark::Counter(double(voxels), benchmark::Counter::kIsRate);
  state.counters["visits_per_voxel"] = double(visits) / double(voxels);
  state.counters["voxels_per_streamline"] = double(voxels) / double(lines);
}
BENCHMARK(BM_VolumeLic128)->Unit(benchmark::kMillisecond)->UseRealTime();

}  // namespace
}  // namespace flowscene

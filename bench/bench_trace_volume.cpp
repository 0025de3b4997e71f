// Trace volumes (issue 4, seed 003): on the 96^3 tornado, about 15,000 evenly
// spaced streamlines advected and voxelized into a 256^3 trace volume (target:
// under 1 s in total on 2 cores; the thesis took 4.1 s to advect and 6.2 s to
// voxelize on a GeForce4), and a new appearance re-rendered at 512^2 by the
// reference (target: under 1 s).
//   build/bin/flowscene_bench --benchmark_filter=TraceVolume
#include "exporters/export_scene.h"
#include "field/builtin_fields.h"
#include "render/raycaster.h"
#include "scene/build_scene.h"
#include "shape/appearance_texture.h"
#include "trace/evenly_spaced.h"
#include "volume/trace_volume.h"

#include <benchmark/benchmark.h>

#include <chrono>
#include <filesystem>
#include <unistd.h>

namespace flowscene {
namespace {

double seconds_since(std::chrono::steady_clock::time_point t) {
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - t).count();
}

// The tornado's evenly spaced lines: d_sep 0.0113 gives about 15,000 of them.
TraceParams tornado_trace_params() {
  TraceParams p;
  p.integrator = Integrator::rk4, p.step = 0.004, p.max_steps = 400;
  return p;
}

void BM_TraceVolumeTornado15k(benchmark::State& state) {
  const UniformGrid field = make_builtin_field("tornado", {{"res", "96"}});
  EvenlySpacedParams placement;
  placement.d_sep = 0.0113;
  const VoxelLattice lattice = VoxelLattice::covering(field.bounds(), 1.0 / 256, "bench", 0);
  ThickLineParams line;
  line.radius = 1.5 / 256;
  double advect = 0, voxelize = 0;
  long long lines = 0, voxels = 0;
  for (auto _ : state) {
    auto t0 = std::chrono::steady_clock::now();
    const CurveSet curves = trace_evenly_spaced(field, tornado_trace_params(), placement);
    advect += seconds_since(t0);
    auto t1 = std::chrono::steady_clock::now();
    const TraceVolume tv = voxelize_trace_volume(curves, line, lattice, {});
    voxelize += seconds_since(t1);
    lines = (long long)curves.curves(), voxels = tv.active_voxels;
  }
  state.counters["lines"] = double(lines);
  state.counters["active_voxels"] = double(voxels);
  state.counters["advect_s"] = advect / double(state.iterations());
  state.counters["voxelize_s"] = voxelize / double(state.iterations());
}
BENCHMARK(BM_TraceVolumeTornado15k)->Unit(benchmark::kMillisecond)->UseRealTime()->Iterations(2);

// The placement alone (the first half of the above), five times: the spread of
// single runs on a noisy machine, for comparing two builds of it.
void BM_EvenlySpacedTornado15k(benchmark::State& state) {
  const UniformGrid field = make_builtin_field("tornado", {{"res", "96"}});
  EvenlySpacedParams placement;
  placement.d_sep = 0.0113;
  long long lines = 0;
  for (auto _ : state) {
    const CurveSet curves = trace_evenly_spaced(field, tornado_trace_params(), placement);
    lines = (long long)curves.curves();
  }
  state.counters["lines"] = double(lines);
}
BENCHMARK(BM_EvenlySpacedTornado15k)->Unit(benchmark::kMillisecond)->UseRealTime()->Iterations(1)->Repetitions(5);

// Re-rendering after a change of appearance: the export is made once; each
// iteration writes the look's texture (no .vdb) and renders 512^2 with one ray per
// pixel, loading included.
void BM_TraceVolumeNewAppearance512(benchmark::State& state) {
  const auto dir = std::filesystem::temp_directory_path() / ("flowscene_bench_trace_" + std::to_string(::getpid()));
  SceneSpec spec = parse_scene(R"(
name = "bench_trace"
field = "builtin:tornado?res=96&time=0"
[streamlines.even]
seeding = "evenly"
d_sep = 0.0113
integrator = "rk4"
step = 0.004
max_steps = 400
[[looks]]
type = "trace_volume"
name = "trace"
streamlines = "even"
voxel_size = 0.00390625
radius = 0.0058
appearance = "lic"
emission = 30
absorption = 30
[camera]
position = [2.1, -1.6, 1.5]
look_at = [0.5, 0.5, 0.45]
fov = 38
[render]
width = 512
height = 512
samples = 1
)", "<bench>");
  export_scene(spec, build_scene(spec), dir);
  // Arg: the look. Each iteration writes its texture anew, as a change of look does
  // (one-slice looks only: the cones' 16 slices would change the manifest too).
  const char* looks[] = {"lic", "streamtube", "strokes"};
  const std::string look = looks[state.range(0)];
  state.SetLabel(look);
  double load = 0, render = 0;
  for (auto _ : state) {
    write_image(dir / "appearance/trace.png", builtin_appearance(look, 16).image);
    ReferenceStats stats;
    Image img = render_reference(dir / "manifest.json", {}, &stats);
    load += stats.load_seconds, render += stats.render_seconds;
    benchmark::DoNotOptimize(img.rgba.data());
  }
  state.counters["load_s"] = load / double(state.iterations());
  state.counters["render_s"] = render / double(state.iterations());
  std::filesystem::remove_all(dir);
}
BENCHMARK(BM_TraceVolumeNewAppearance512)->DenseRange(0, 2)->Unit(benchmark::kMillisecond)->UseRealTime()->Iterations(3);

}  // namespace
}  // namespace flowscene

// Curvilinear grids (issue 8): RK4 steps per second on the combustor's warped grid
// against the same field resampled onto a uniform grid of about the same cell
// count (target: within 3x), and the cell-to-cell volume ray caster.
//   build/bin/flowscene_bench --benchmark_filter=Combustor
#include "field/curvilinear_grid.h"
#include "field/uniform_grid.h"
#include "io/field_io.h"
#include "render/curvilinear_volume.h"
#include "trace/seeding.h"
#include "trace/streamlines.h"

#include <benchmark/benchmark.h>

#include <cmath>
#include <filesystem>
#include <memory>

namespace flowscene {
namespace {

const CurvilinearGrid* combustor() {
  static std::unique_ptr<Field> field = [] {
    const std::string grid = std::string(FLOWSCENE_SHARED_DATA_DIR) + "/vtkdata/combxyz.bin";
    if (!std::filesystem::exists(grid)) return std::unique_ptr<Field>();
    return read_field_file(grid, {{"q", "combq.bin"}});
  }();
  return dynamic_cast<const CurvilinearGrid*>(field.get());
}

// The combustor sampled at the nodes of a uniform grid with as many cells.
const UniformGrid& combustor_uniform() {
  static const UniformGrid grid = [] {
    const CurvilinearGrid& c = *combustor();
    const Bounds3 b = c.bounds();
    const Vec3 e = b.extent();
    const double h = std::cbrt(e.x * e.y * e.z / double(c.cell_count()));
    const GridDims d{int(e.x / h) + 1, int(e.y / h) + 1, int(e.z / h) + 1};
    UniformGrid u(d, b.min, {e.x / (d.nx - 1), e.y / (d.ny - 1), e.z / (d.nz - 1)});
    for (int k = 0; k < d.nz; ++k)
      for (int j = 0; j < d.ny; ++j)
        for (int i = 0; i < d.nx; ++i) {
          const Sample s = c.sample(u.node_position(i, j, k));
          const float nan = std::nanf("");
          u.set_node(i, j, k, s.status == SampleStatus::ok ? std::array<float, 3>{float(s.v.x), float(s.v.y), float(s.v.z)}
                                                           : std::array<float, 3>{nan, nan, nan});
        }
    return u;
  }();
  return grid;
}

// Seeds inside the combustor's flow, the same for both grids.
std::vector<Point3> combustor_seeds() {
  const Bounds3 b = combustor()->bounds();
  Bounds3 inner{b.min + b.extent() * 0.2, b.max - b.extent() * 0.2};
  return seed_random_box(inner, 2000, 5);
}

void trace_rate(benchmark::State& state, const Field& field) {
  const auto seeds = combustor_seeds();
  TraceParams p;
  p.step = 0.05;  // about half the smallest cell edge (0.104)
  p.max_steps = 500;
  p.direction = TraceDirection::both;
  long long steps = 0;
  for (auto _ : state) {
    TraceStats stats;
    CurveSet c = trace_streamlines(field, seeds, p, &stats);
    benchmark::DoNotOptimize(c.positions.data());
    steps += stats.steps;
  }
  state.counters["steps_per_second"] = benchmark::Counter(double(steps), benchmark::Counter::kIsRate);
}

void BM_Rk4CombustorCurvilinear(benchmark::State& state) {
  if (!combustor()) return state.SkipWithError("shared data not present");
  trace_rate(state, *combustor());
}
BENCHMARK(BM_Rk4CombustorCurvilinear)->Unit(benchmark::kMillisecond)->UseRealTime();

void BM_Rk4CombustorUniform(benchmark::State& state) {
  if (!combustor()) return state.SkipWithError("shared data not present");
  trace_rate(state, combustor_uniform());
}
BENCHMARK(BM_Rk4CombustorUniform)->Unit(benchmark::kMillisecond)->UseRealTime();

// 256 x 256 pixels of the combustor's density, cell to cell, one sample per cell.
void BM_CurvilinearVolumeCombustor(benchmark::State& state) {
  if (!combustor()) return state.SkipWithError("shared data not present");
  const CurvilinearGrid& c = *combustor();
  CurvilinearVolumeOptions o;
  for (const auto& b : c.blocks()) o.node_values.push_back(b.scalars[0]);  // density
  o.desc.value_min = 0.2, o.desc.value_max = 0.71;
  o.desc.absorption = 0.3, o.desc.emission = 0.3;
  o.max_step = double(state.range(0)) / 100.0;
  CameraDesc cam;
  cam.position = {-14, -20, 44}, cam.look_at = {8, 0, 30}, cam.up = {0, 0, 1}, cam.fov_deg = 40;
  long long cells = 0;
  for (auto _ : state) {
    CurvilinearVolumeStats stats;
    Image img = render_curvilinear_volume(c, o, cam, 256, 256, &stats);
    benchmark::DoNotOptimize(img.rgba.data());
    cells += stats.cells_crossed;
  }
  state.counters["cells_per_second"] = benchmark::Counter(double(cells), benchmark::Counter::kIsRate);
}
// Arg: largest sample spacing inside a cell, hundredths of a world unit (0: one per cell).
BENCHMARK(BM_CurvilinearVolumeCombustor)->Arg(0)->Arg(5)->Unit(benchmark::kMillisecond)->UseRealTime();

}  // namespace
}  // namespace flowscene

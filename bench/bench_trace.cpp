// Streamline throughput: RK4 steps per second on the 256^3 tornado with 10,000
// seeds, the streamline-engine issue's speed target (>= 15 M steps/s on 2 cores).
#include "field/builtin_fields.h"
#include "trace/streamlines.h"
#include "trace/seeding.h"

#include <benchmark/benchmark.h>

namespace flowscene {
namespace {

const UniformGrid& tornado256() {
  static const UniformGrid grid = make_builtin_field("tornado", {{"res", "256"}});
  return grid;
}

void BM_Rk4Tornado256(benchmark::State& state) {
  const UniformGrid& g = tornado256();
  auto seeds = seed_random_box(g.bounds(), int(state.range(0)), 1);
  TraceParams p;
  p.step = 0.5 / 255;  // half a cell
  p.max_steps = 200;
  p.detect_loops = state.range(1) != 0;
  long long steps = 0;
  for (auto _ : state) {
    TraceStats stats;
    CurveSet c = trace_streamlines(g, seeds, p, &stats);
    benchmark::DoNotOptimize(c.positions.data());
    steps += stats.steps;
  }
  state.counters["steps_per_second"] = benchmark::Counter(double(steps), benchmark::Counter::kIsRate);
}
// Args: seeds, loop detection (1 = on, the default).
BENCHMARK(BM_Rk4Tornado256)->Args({10000, 1})->Args({10000, 0})->Unit(benchmark::kMillisecond)->UseRealTime();

}  // namespace
}  // namespace flowscene

// Streamline throughput: RK4 steps per second on the 256^3 tornado with 10,000
// seeds, the streamline-engine issue's speed target (>= 15 M steps/s on 2 cores).
#include "field/builtin_fields.h"
#include "trace/streamlines.h"
#include "trace/seeding.h"

#include <benchmark/benchmark.h>

#include <cmath>
#include <vector>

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


// Trilinear sampling alone, along a straight path a tenth of a cell per sample
// (as tracing does): the cost floor under every integrator.
void BM_SampleUniformGrid(benchmark::State& state) {
  const UniformGrid& g = tornado256();
  const Bounds3 b = g.bounds();
  const Vec3 step = b.extent() * (0.1 / 255 / std::sqrt(3.0));
  double sum = 0;
  long long n = 0;
  for (auto _ : state) {
    Point3 p = b.min + b.extent() * 0.01;
    for (int i = 0; i < 2000; ++i, p = p + step) {
      Sample s = g.sample(p);
      sum += s.v.x;
    }
    n += 2000;
  }
  benchmark::DoNotOptimize(sum);
  state.counters["samples_per_second"] = benchmark::Counter(double(n), benchmark::Counter::kIsRate);
}
BENCHMARK(BM_SampleUniformGrid);

// Sampling as a tracer does it: each position depends on the previous sample,
// for 1 or 8 independent walkers from random seeds interleaved, a tenth of a cell a
// sample; a walker that leaves the domain stops (only samples inside count).
// Args: walkers, grid (0: the 256^3 tornado, 200 MB; 1: a 32^3 one that fits in L2),
// prefetch (1: every fifth sample asks for the cells three cells ahead, as the
// RK4 tracer asks once a step).
// Measured on the 2-core machine: about 20 M samples/s with one walker on either
// grid, so a single chain is bound by the latency of its arithmetic, not by
// memory; 27 M (256^3) and 36-39 M (32^3) with eight, and 37 M on 256^3 with the
// prefetch (1.2-1.3x in the same minutes): four such samples a step would allow
// about 18 M RK4 steps/s on 2 cores if a step cost nothing else. An AVX-512 version that
// gathers eight walkers' corners at once (tried, bit-identical results) ran no
// faster than one walker.
void BM_SampleChain(benchmark::State& state) {
  static const UniformGrid g32 = make_builtin_field("tornado", {{"res", "32"}});
  const UniformGrid& g = state.range(1) ? g32 : tornado256();
  const auto seeds = seed_random_box(g.bounds(), 2000, 1);
  const int lanes = int(state.range(0));
  const bool prefetch = state.range(2) != 0;
  const double h = 0.1 * g.spacing().x;
  long long n = 0;
  for (auto _ : state) {
    for (std::size_t s0 = 0; s0 + std::size_t(lanes) <= seeds.size(); s0 += std::size_t(lanes)) {
      Point3 p[8];
      bool alive[8];
      for (int l = 0; l < lanes; ++l) p[l] = seeds[s0 + std::size_t(l)], alive[l] = true;
      for (int i = 0; i < 400; ++i)
        for (int l = 0; l < lanes; ++l) {
          if (!alive[l]) continue;
          const Sample s = g.sample(p[l]);
          if (s.status != SampleStatus::ok) {
            alive[l] = false;
            continue;
          }
          ++n;
          if (prefetch && i % 5 == 0) g.prefetch(p[l] + s.v * (30 * h / length(s.v)));
          p[l] = p[l] + s.v * (h / length(s.v));
        }
      benchmark::DoNotOptimize(p);
    }
  }
  state.counters["samples_per_second"] = benchmark::Counter(double(n), benchmark::Counter::kIsRate);
}
BENCHMARK(BM_SampleChain)
    ->Args({1, 0, 0})
    ->Args({1, 1, 0})
    ->Args({8, 0, 0})
    ->Args({8, 1, 0})
    ->Args({8, 0, 1})
    ->Unit(benchmark::kMillisecond);

// The arithmetic floor of one RK4 streamline traced alone on the 256^3 tornado:
// four dependent samples and normalizations, nothing recorded. Stepping two or
// four such curves in turn on one thread (tried) gained 9 % and nothing: a whole
// step is too long for the out-of-order window to overlap two curves' chains.
// Taking each stage for several curves in lockstep, as trace_streamlines now does
// for RK4 on uniform grids, overlaps them: with a prefetch of the cells each curve
// reaches in about three steps, 8 curves did 1.4-1.6x this loop's steps (a probe).
// Holding x, y, z in one AVX register (tried, same bits) was 10-15 % slower: the
// chain is latency-bound, and the lane shuffles lengthen it.
void BM_BareRk4Steps(benchmark::State& state) {
  const UniformGrid& g = tornado256();
  const Bounds3 b = g.bounds();
  auto seeds = seed_random_box(b, 10000, 1);
  const double h = 0.5 / 255;
  auto dir = [&](Point3 p, bool& ok) {
    Sample s = g.sample(p);
    ok = ok && s.status == SampleStatus::ok;
    double sp = length(s.v);
    return sp > 0 ? s.v * (1.0 / sp) : Vec3{};
  };
  long long steps = 0;
  double sink = 0;
  for (auto _ : state) {
    for (const Point3& seed : seeds) {
      Point3 p = seed;
      bool ok = true;
      Vec3 k1 = dir(p, ok);
      for (int i = 0; i < 200 && ok; ++i, ++steps) {
        Vec3 k2 = dir(p + k1 * (0.5 * h), ok), k3 = dir(p + k2 * (0.5 * h), ok), k4 = dir(p + k3 * h, ok);
        p = p + (k1 + 2.0 * k2 + 2.0 * k3 + k4) * (h / 6.0);
        k1 = dir(p, ok);
      }
      sink += p.x;
    }
  }
  benchmark::DoNotOptimize(sink);
  state.counters["steps_per_second"] = benchmark::Counter(double(steps), benchmark::Counter::kIsRate);
}
BENCHMARK(BM_BareRk4Steps)->Unit(benchmark::kMillisecond)->UseRealTime();
}  // namespace
}  // namespace flowscene

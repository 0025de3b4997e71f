// The reference ray caster on the exported demo scene (320x240, tubes + volume).
#include "exporters/export_scene.h"
#include "render/raycaster.h"
#include "scene/build_scene.h"

#include <benchmark/benchmark.h>

#include <filesystem>
#include <unistd.h>

namespace flowscene {
namespace {

void BM_ReferenceDemo(benchmark::State& state) {
  auto dir = std::filesystem::temp_directory_path() / ("flowscene_bench_" + std::to_string(::getpid()));
  SceneSpec spec = parse_scene(demo_scene_text(), "<demo>");
  spec.render.width = int(state.range(0));
  spec.render.height = int(state.range(0)) * 3 / 4;
  export_scene(spec, build_scene(spec), dir);
  for (auto _ : state) {
    Image img = render_reference(dir / "manifest.json", {});
    benchmark::DoNotOptimize(img.rgba.data());
  }
  std::filesystem::remove_all(dir);
}
BENCHMARK(BM_ReferenceDemo)->Arg(320)->Unit(benchmark::kMillisecond)->UseRealTime();

}  // namespace
}  // namespace flowscene

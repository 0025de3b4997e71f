#include "scene/build_scene.h"

#include "field/field_spec.h"
#include "shape/colormap.h"
#include "trace/seeding.h"
#include "volume/speed_density.h"

#include <algorithm>
#include <chrono>

namespace flowscene {

namespace {
class StageTimer {
 public:
  explicit StageTimer(std::vector<std::pair<std::string, double>>& out) : out_(out) {}
  void done(const std::string& stage) {
    auto now = std::chrono::steady_clock::now();
    out_.emplace_back(stage, std::chrono::duration<double>(now - start_).count());
    start_ = now;
  }

 private:
  std::vector<std::pair<std::string, double>>& out_;
  std::chrono::steady_clock::time_point start_ = std::chrono::steady_clock::now();
};

std::vector<Point3> make_seeds(const SeedingSpec& s) {
  if (s.type == "rake") return seed_rake(s.a, s.b, s.count);
  return seed_random_box(s.box, s.count, s.rng_seed);
}
}  // namespace

BuiltScene build_scene(const SceneSpec& spec, const ProgressCallback& progress) {
  BuiltScene out;
  StageTimer timer(out.stage_seconds);
  auto field = load_field(parse_field_spec(spec.field));
  out.bounds = field->bounds();
  timer.done("field");

  for (const auto& tube : spec.tubes) {
    auto set = std::find_if(spec.streamlines.begin(), spec.streamlines.end(),
                            [&](const auto& s) { return s.name == tube.streamlines; });
    BuiltTubes built;
    built.name = set->name;
    built.curves = trace_streamlines(*field, make_seeds(set->seeding), set->trace, &built.stats, progress);
    const CurveSet& c = built.curves;
    built.radius.assign(c.points(), float(tube.radius));
    double max_speed = 0;
    for (double s : c.speed) max_speed = std::max(max_speed, s);
    built.color.resize(c.points());
    for (std::size_t i = 0; i < c.points(); ++i)
      built.color[i] = tube.color_by == "constant"
                           ? tube.color
                           : colormap_linear(tube.colormap, max_speed > 0 ? c.speed[i] / max_speed : 0.0);
    out.tubes.push_back(std::move(built));
  }
  timer.done("trace");

  if (spec.density) {
    out.density = make_speed_density(*field, {spec.density->voxel_size, spec.density->low});
    if (progress) progress("volume", 1.0);
  }
  timer.done("volume");
  return out;
}

}  // namespace flowscene

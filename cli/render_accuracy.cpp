#include "render_accuracy.h"

#include "backends.h"
#include "exporters/export_scene.h"
#include "exporters/povray_writer.h"
#include "exporters/svg_plot.h"
#include "progress_bar.h"
#include "render/compare.h"
#include "render/raycaster.h"
#include "scene/build_scene.h"
#include "util/errors.h"
#include "util/write_file.h"

#include <nlohmann/json.hpp>

#include <chrono>
#include <cmath>
#include <cstdio>
#include <iostream>

namespace flowscene {

namespace {

struct Setting {
  std::string name;  // what is swept: "step_voxels" or "samples"
  double value = 0;
};

struct Row {
  std::string renderer;
  Setting setting;
  double rmse = 0, psnr = 0, seconds = 0;
};

double seconds_since(std::chrono::steady_clock::time_point t0) {
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
}

// The manifest with the ray-march step of everything marched (volumes and trace
// volumes; the reference's isosurfaces are exact and take none) and the sample
// count replaced.
Manifest with_settings(const Manifest& m, double step_voxels, int samples) {
  Manifest out = m;
  for (auto& v : out.volumes) v.step_voxels = step_voxels;
  for (auto& v : out.trace_volumes) v.step_voxels = step_voxels;
  if (samples > 0) out.render.samples = samples;
  return out;
}

// Renders one setting of one backend into png; returns the wall-clock seconds.
double render_setting(const std::string& backend, const Manifest& base, const std::filesystem::path& scene_dir,
                      double step_voxels, int samples, const std::filesystem::path& png) {
  const Manifest m = with_settings(base, step_voxels, samples);
  if (backend == "povray") {
    write_povray_scene(m, scene_dir);  // the media samples follow the step
    return render_with_povray(scene_dir, png, m.render.width, m.render.height,
                              pixel_grid_side(m.render.samples, ReferenceOptions{}.aa_max), m.render.transparent)
        .seconds;
  }
  // Beside the real manifest, so its relative file paths still hold.
  const std::filesystem::path file = scene_dir / "manifest_accuracy.json";
  write_file_atomic(file, manifest_to_json(m));
  if (backend == "blender") return render_with_blender(file, png).seconds;
  const auto t0 = std::chrono::steady_clock::now();
  write_image(png, render_reference(file, {}));
  return seconds_since(t0);
}

std::string number_text(double v) {
  char text[32];
  std::snprintf(text, sizeof text, "%g", v);
  return text;
}

}  // namespace

int run_render_accuracy(SceneSpec spec, const RenderAccuracyRequest& request) {
  if (request.width > 0) spec.render.width = request.width, spec.render.height = request.height;
  const std::filesystem::path out = request.out_dir, scene_dir = out / "scene";
  ProgressCallback progress = terminal_progress();
  BuiltScene built = build_scene(spec, progress);
  finish_progress_line();
  const Manifest manifest = export_scene(spec, built, scene_dir);
  const bool marched = !manifest.volumes.empty() || !manifest.trace_volumes.empty();
  if (!marched) std::cerr << "accuracy: the scene has no volumes or trace volumes; the step changes nothing\n";

  // Settings, coarse to fine; the last of each list is the converged image.
  const std::vector<double> steps = {2, 1, 0.5, 0.25, 0.125};
  const double converged_step = 1.0 / 32;
  const std::vector<int> samples = {1, 4, 16, 64};
  const int converged_samples = 256;
  // Blender's sweep keeps the scene's own step (the first marched thing's).
  const double step = !manifest.volumes.empty()         ? manifest.volumes.front().step_voxels
                      : !manifest.trace_volumes.empty() ? manifest.trace_volumes.front().step_voxels
                                                        : 0.5;

  std::vector<Row> rows;
  for (const auto& backend : request.backends) {
    const bool by_samples = backend == "blender";
    const std::filesystem::path dir = out / backend;
    std::filesystem::create_directories(dir);  // the external renderers write their image and log there
    std::cerr << "accuracy: " << backend << " converged image\n";
    const std::filesystem::path converged_png = dir / "converged.png";
    const double converged_seconds =
        render_setting(backend, manifest, scene_dir, by_samples ? step : converged_step,
                       by_samples ? converged_samples : 0, converged_png);
    const Image converged = read_image(converged_png);
    const std::size_t n = by_samples ? samples.size() : steps.size();
    for (std::size_t i = 0; i < n; ++i) {
      const Setting s = by_samples ? Setting{"samples", double(samples[i])} : Setting{"step_voxels", steps[i]};
      std::cerr << "accuracy: " << backend << " " << s.name << " " << number_text(s.value) << "\n";
      const std::filesystem::path png = dir / (s.name + "_" + number_text(s.value) + ".png");
      const double seconds = render_setting(backend, manifest, scene_dir, by_samples ? step : s.value,
                                            by_samples ? int(s.value) : 0, png);
      const ImageMetrics m = compare_images(read_image(png), converged);
      rows.push_back({backend, s, m.rmse, std::isfinite(m.psnr) ? m.psnr : 999.0, seconds});
    }
    rows.push_back({backend,
                    by_samples ? Setting{"samples", double(converged_samples)} : Setting{"step_voxels", converged_step},
                    0.0, 999.0, converged_seconds});
  }
  // Put the exported scene's own files back the way the export wrote them.
  write_povray_scene(manifest, scene_dir);

  nlohmann::ordered_json j;
  j["description"] =
      "Rendering error against run time: each renderer's image at a setting against its own converged image "
      "(reference and POV-Ray: ray-march step 1/32 voxel; Blender: 256 samples). rmse over RGB of the stored PNG "
      "values in [0, 1]; the converged rows have error 0 by definition.";
  j["scene"] = spec.name;
  j["width"] = spec.render.width;
  j["height"] = spec.render.height;
  j["rows"] = nlohmann::ordered_json::array();
  for (const auto& r : rows)
    j["rows"].push_back({{"renderer", r.renderer},
                         {"setting", r.setting.name},
                         {"value", r.setting.value},
                         {"rmse", r.rmse},
                         {"psnr", r.psnr},
                         {"seconds", r.seconds}});
  // One panel, a series per renderer: the step for the reference and POV-Ray, the
  // sample count for Blender.
  PlotPanel panel{"error against seconds", {}};
  for (const auto& backend : request.backends) {
    panel.series.push_back({backend + (backend == "blender" ? " (samples)" : " (ray-march step)"), {}});
    for (const auto& r : rows)
      if (r.renderer == backend && r.rmse > 0) panel.series.back().points.push_back({r.seconds, r.rmse});
  }
  const std::vector<PlotPanel> panels{panel};
  write_file_atomic(out / "accuracy_render.json", j.dump(2) + "\n");
  write_file_atomic(out / "accuracy_render.svg",
                    loglog_svg("flowscene rendering: image error against run time (" + spec.name + ", " +
                                   std::to_string(spec.render.width) + "x" + std::to_string(spec.render.height) + ")",
                               panels, "seconds (wall clock)", "RMS error against the converged image", 1));
  std::printf("%-10s %-12s %8s %12s %9s %10s\n", "renderer", "setting", "value", "rmse", "psnr", "seconds");
  for (const auto& r : rows)
    std::printf("%-10s %-12s %8s %12.3e %9.1f %10.3f\n", r.renderer.c_str(), r.setting.name.c_str(),
                number_text(r.setting.value).c_str(), r.rmse, r.psnr, r.seconds);
  std::cout << "wrote " << (out / "accuracy_render.json").string() << " and " << (out / "accuracy_render.svg").string()
            << "\n";
  return 0;
}

}  // namespace flowscene

#include "render_pipeline.h"
#include "resampling_check.h"

#include "backends.h"
#include "exporters/export_scene.h"
#include "progress_bar.h"
#include "resampling_check.h"
#include "render/compare.h"
#include "render/raycaster.h"
#include "scene/build_scene.h"
#include "util/errors.h"
#include "util/parse_number.h"
#include "util/write_file.h"

#include <nlohmann/json.hpp>

#include <chrono>
#include <cmath>
#include <iostream>
#include <optional>

namespace flowscene {

std::vector<std::string> parse_backends(const std::string& text) {
  std::vector<std::string> out;
  std::size_t start = 0;
  while (start <= text.size()) {
    std::size_t comma = text.find(',', start);
    std::string name = text.substr(start, comma == std::string::npos ? std::string::npos : comma - start);
    if (name != "reference" && name != "blender" && name != "povray")
      throw UsageError("--backends: unknown backend '" + name + "' (known: reference, blender, povray)");
    out.push_back(name);
    if (comma == std::string::npos) break;
    start = comma + 1;
  }
  return out;
}

void parse_size(const std::string& text, int& width, int& height) {
  auto x = text.find('x');
  if (x == std::string::npos) throw UsageError("--size: expected WxH, got '" + text + "'");
  double w = parse_double(text.substr(0, x), "--size width"), h = parse_double(text.substr(x + 1), "--size height");
  if (w != std::floor(w) || h != std::floor(h) || w < 1 || h < 1 || w > 16384 || h > 16384)
    throw UsageError("--size: width and height must be whole numbers in 1..16384, got '" + text + "'");
  width = int(w);
  height = int(h);
}

namespace {
using nlohmann::ordered_json;

// Exports one scene (one frame) into `out`, a folder in `staging`, and renders
// it with each backend; returns its report and sets exit_code to 1 when a
// renderer failed.
ordered_json render_scene(const SceneSpec& spec, const RenderRequest& request, const std::filesystem::path& out,
                          StagingFolder& staging, int& exit_code) {
  ProgressCallback progress = terminal_progress();
  BuiltScene built = build_scene(spec, progress);
  finish_progress_line();

  auto t_export = std::chrono::steady_clock::now();
  Manifest manifest = export_scene(spec, built, out);
  double export_seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t_export).count();

  ordered_json report;
  report["scene"] = spec.name;
  report["validation"] = spec.render.validation;
  report["width"] = spec.render.width;
  report["height"] = spec.render.height;
  ordered_json stages;
  for (const auto& [stage, s] : built.stage_seconds) stages[stage] = s;
  stages["export"] = export_seconds;
  report["stage_seconds"] = stages;
  std::size_t curves = 0, points = 0;
  long long steps = 0;
  for (const auto& t : built.tubes) curves += t.curves.curves(), points += t.curves.points(), steps += t.stats.steps;
  report["curves"] = curves;
  report["points"] = points;
  report["steps"] = steps;
  // Curve simplification to the image (Douglas-Peucker at render.simplify_pixels).
  std::size_t traced_points = 0;
  double max_px = 0, max_world = 0;
  for (const auto& t : built.tubes) {
    traced_points += spec.simplify_pixels > 0 ? t.simplified.points_before : t.curves.points();
    max_px = std::max(max_px, t.simplified.max_error_pixels), max_world = std::max(max_world, t.simplified.max_error_world);
  }
  report["simplification"] = {{"tolerance_pixels", spec.simplify_pixels},
                              {"points_traced", traced_points},
                              {"points_kept", points},
                              {"max_error_pixels", max_px},
                              {"max_error_world", max_world}};
  report["volume_active_voxels"] = built.density ? built.density->activeVoxelCount() : 0;
  // Each trace volume: the lines voxelized, the chords they became, what is stored.
  if (!built.trace_volumes.empty()) {
    report["trace_volumes"] = ordered_json::array();
    for (const auto& tv : built.trace_volumes) {
      std::error_code ec;
      const auto bytes = std::filesystem::file_size(out / "volumes" / (tv.name + ".vdb"), ec);
      report["trace_volumes"].push_back({{"name", tv.name},
                                         {"lines", tv.lines},
                                         {"segments", tv.volume.segments},
                                         {"covered_voxels", tv.volume.active_voxels},
                                         {"tuple_voxels", (long long)tv.volume.trace_id->activeVoxelCount()},
                                         {"file_bytes", ec ? 0 : (long long)bytes}});
    }
  }
  // Each isosurface: its level among the quantity's values, and the band stored.
  if (!built.isosurfaces.empty()) {
    report["isosurfaces"] = ordered_json::array();
    for (const auto& iso : built.isosurfaces) {
      std::error_code ec;
      const auto bytes = std::filesystem::file_size(out / "isosurfaces" / (iso.name + ".vdb"), ec);
      report["isosurfaces"].push_back({{"name", iso.name},
                                       {"level", iso.grid.level},
                                       {"value_range", {iso.value_min, iso.value_max}},
                                       {"inside_voxels", iso.grid.inside_voxels},
                                       {"stored_voxels", iso.grid.stored_voxels},
                                       {"file_bytes", ec ? 0 : (long long)bytes}});
    }
  }
  // Each scalar volume: how much of its lattice is stored, and the file it made.
  report["volumes"] = ordered_json::array();
  for (const auto& v : built.volumes) {
    std::error_code ec;
    const auto bytes = std::filesystem::file_size(out / "volumes" / (v.name + ".vdb"), ec);
    report["volumes"].push_back({{"name", v.name},
                                 {"active_voxels", v.active_voxels},
                                 {"lattice_voxels", v.lattice_voxels},
                                 {"active_fraction", v.lattice_voxels ? double(v.active_voxels) / v.lattice_voxels : 0.0},
                                 {"value_range", {v.value_min, v.value_max}},
                                 {"file_bytes", ec ? 0 : (long long)bytes}});
    if (v.resampling) {
      const ResamplingError& r = *v.resampling;
      const double range = r.value_range > 0 ? r.value_range : 1.0;
      report["volumes"].back()["resampling_error"] = {{"test_points", r.points},
                                                      {"max_abs", r.max_abs},
                                                      {"rms", r.rms},
                                                      {"value_range", r.value_range},
                                                      {"max_relative", r.max_abs / range},
                                                      {"rms_relative", r.rms / range}};
    }
  }
  report["meshes"] = ordered_json::array();
  for (const auto& m : built.meshes)
    report["meshes"].push_back({{"name", m.name}, {"triangles", m.mesh.triangles.size()}, {"vertices", m.mesh.positions.size()}});
  report["glyphs"] = ordered_json::array();
  for (const auto& g : built.glyphs)
    report["glyphs"].push_back({{"name", g.name}, {"instances", g.instances.size()}, {"shape_triangles", g.shape.triangles.size()}});
  report["renderers"] = ordered_json::object();

  const std::filesystem::path manifest_file = out / "manifest.json";
  if (!request.export_only) {
    std::optional<Image> reference;
    for (const auto& backend : request.backends) {
      const std::filesystem::path png = out / (backend + ".png");
      ordered_json r;
      r["image"] = backend + ".png";
      try {
        if (backend == "reference") {
          ReferenceStats st;
          auto t0 = std::chrono::steady_clock::now();
          Image img = render_reference(manifest_file, {}, &st, progress);
          finish_progress_line();
          write_image(png, img);
          r["seconds"] = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
          r["bvh_build_seconds"] = st.build_seconds;
          r["rays"] = st.rays;
          // Curvilinear fields: each exported volume against the cells it came from.
          if (const auto check = check_resampling_in_images(built, manifest, out); !check.empty())
            report["resampling_images"] = check;
        } else if (backend == "blender") {
          std::cerr << "blender: rendering " << staging.shown(png.string()) << "\n";
          r["seconds"] = render_with_blender(manifest_file, png).seconds;
        } else {
          std::cerr << "povray: rendering " << staging.shown(png.string()) << "\n";
          // The same n x n supersampling as the reference.
          int aa = pixel_grid_side(manifest.render.samples, ReferenceOptions{}.aa_max);
          r["seconds"] = render_with_povray(out, png, manifest.render.width, manifest.render.height, aa,
                                            manifest.render.transparent)
                             .seconds;
        }
        if (manifest.render.print_inverted) invert_png_for_print(png);  // the same for every renderer
        // Every image is compared with the reference, when the reference was rendered.
        if (backend == "reference") {
          reference = read_image(png);
        } else if (reference) {
          Image img = read_image(png);
          ImageMetrics mt = compare_images(img, *reference);
          write_image(out / (backend + "_diff.png"), difference_image(img, *reference));
          r["psnr_vs_reference"] = std::isfinite(mt.psnr) ? mt.psnr : 999.0;
          r["rmse_vs_reference"] = mt.rmse;
          r["max_abs_vs_reference"] = mt.max_abs;
          r["differing_fraction_vs_reference"] = mt.differing_fraction;
        }
      } catch (const std::exception& e) {
        const std::string message = one_line(staging.shown(e.what()));
        std::cerr << "flowscene: " << message << "\n";
        r["error"] = message;
        exit_code = 1;
        // An image of an earlier run must not stand beside a report of this one.
        for (const std::string& stale : {backend + ".png", backend + "_diff.png"})
          staging.remove_on_commit((out / stale).lexically_relative(staging.path()));
      }
      report["renderers"][backend] = r;
    }
  }
  return report;
}

// run_render's work, every file written into the staging folder.
void run_staged(SceneSpec& spec, const RenderRequest& request, StagingFolder& staging, int& exit_code) {
  const std::filesystem::path& out = staging.path();
  ordered_json report;
  if (request.frames <= 0) {
    report = render_scene(spec, request, out, staging, exit_code);
  } else {
    // Each frame is a scene of its own (animated planes move), exported into
    // frames/NNNN; its images are also copied out as BACKEND_NNNN.png.
    report = {{"scene", spec.name}, {"frames", ordered_json::array()}};
    spec.frames = request.frames;
    for (int f = 1; f <= request.frames; ++f) {
      char number[16];
      std::snprintf(number, sizeof number, "%04d", f);
      std::cerr << "frame " << f << " of " << request.frames << "\n";
      spec.frame = f;
      const std::filesystem::path dir = out / "frames" / number;
      ordered_json r = render_scene(spec, request, dir, staging, exit_code);
      for (const auto& backend : request.export_only ? std::vector<std::string>{} : request.backends) {
        const std::string copy = backend + "_" + number + ".png";
        if (std::filesystem::exists(dir / (backend + ".png")))
          std::filesystem::copy_file(dir / (backend + ".png"), out / copy, std::filesystem::copy_options::overwrite_existing);
        else
          staging.remove_on_commit(copy);
      }
      r["frame"] = f;
      r["folder"] = "frames/" + std::string(number);
      report["frames"].push_back(r);
    }
  }
  write_file_atomic(out / "report.json", report.dump(2) + "\n");
  staging.commit();
  std::cout << report.dump(2) << "\n";
}
}  // namespace

int run_render(SceneSpec spec, const RenderRequest& request) {
  if (request.width > 0) spec.render.width = request.width, spec.render.height = request.height;
  if (request.validation) spec.render.validation = true;
  int exit_code = 0;
  // Everything goes to a staging folder first: bad input found part way (a
  // manifest the export cannot read back, a frame that fails) leaves the output
  // folder as it was. A renderer that fails is reported, not bad input: the rest
  // of the run is kept.
  StagingFolder staging(request.out_dir);
  try {
    run_staged(spec, request, staging, exit_code);
  } catch (const UsageError& e) {
    throw UsageError(staging.shown(e.what()));  // messages name files where they would have been
  } catch (const std::exception& e) {
    throw RunError(staging.shown(e.what()));
  }
  return exit_code;
}

}  // namespace flowscene

// flowscene: the command line (DESIGN.md, "Command line"). Each subcommand parses
// its options here and calls the library; only this file maps exceptions to exit
// codes: 0 success, 1 failure at run time, 2 bad usage.
#include "field/field_spec.h"
#include "io/field_io.h"
#include "progress_bar.h"
#include "render/compare.h"
#include "render/image.h"
#include "render/raycaster.h"
#include "render_pipeline.h"
#include "scene/manifest.h"
#include "scene/plan.h"
#include "scene/scene_spec.h"
#include "shape/appearance_texture.h"
#include "accuracy_command.h"
#include "render_accuracy.h"
#include "histogram_command.h"
#include "trace_command.h"
#include "util/errors.h"
#include "util/parse_number.h"
#include "util/write_file.h"

#include <CLI/CLI.hpp>
#include <nlohmann/json.hpp>
#include <tbb/global_control.h>
#include <tbb/info.h>

#include <chrono>
#include <cstdio>
#include <iostream>
#include <sstream>

namespace flowscene {
namespace {

struct RenderArgs {
  std::string out_dir;
  std::string backends = "reference,blender,povray";
  std::string size;
  bool validation = false;
};

void add_render_options(CLI::App* cmd, RenderArgs& a, const std::string& default_out) {
  a.out_dir = default_out;
  cmd->add_option("--out", a.out_dir, "Folder for the exported scene, images and report.json")->capture_default_str();
  cmd->add_option("--backends", a.backends, "Comma-separated renderers: reference, blender, povray")
      ->capture_default_str();
  cmd->add_option("--size", a.size, "Image size WxH in pixels (default: the scene's)");
  cmd->add_flag("--validation", a.validation,
                "Emission-only materials and identical colour handling, so the renderers' images can be compared");
}

RenderRequest make_request(const RenderArgs& a) {
  RenderRequest r;
  r.out_dir = a.out_dir;
  r.backends = parse_backends(a.backends);
  if (!a.size.empty()) parse_size(a.size, r.width, r.height);
  r.validation = a.validation;
  return r;
}


int run(int argc, char** argv) {
  CLI::App app{"flowscene: 3D vector fields to publishable figures"};
  app.require_subcommand(1);
  int threads = 0;
  app.add_option("--threads", threads, "Worker threads (0: all cores); results are identical for any count");

  RenderArgs demo_args;
  auto* demo = app.add_subcommand("demo", "Run the embedded tornado scene through every renderer");
  add_render_options(demo, demo_args, "flowscene-demo");

  RenderArgs render_args;
  std::string scene_file;
  int frames = 0;
  auto* render = app.add_subcommand("render", "Export a scene file and render it with each backend");
  render->add_option("SCENE", scene_file, "Scene file (.toml)")->required();
  render->add_option("--frames", frames,
                     "Animation frames: sections and arrows with animate = true sweep through the domain; "
                     "images BACKEND_0001.png ... beside frames/NNNN/")
      ->check(CLI::Range(1, 100000));
  add_render_options(render, render_args, "flowscene-out");

  std::string plan_file;
  bool plan_files_only = false;
  auto* plan = app.add_subcommand("plan", "Print what a scene computes and writes, for which look, and what it leaves out");
  plan->add_option("SCENE", plan_file, "Scene file (.toml), or 'demo' for the embedded demo")->required();
  plan->add_flag("--files", plan_files_only, "Print only the files the export writes, one per line");

  std::string export_file, export_out = "flowscene-out";
  auto* exp = app.add_subcommand("export", "Export a scene file (manifest, curves, volumes, POV-Ray) without rendering");
  exp->add_option("SCENE", export_file, "Scene file (.toml)")->required();
  exp->add_option("--out", export_out, "Output folder")->capture_default_str();

  std::string sample_field;
  std::vector<std::string> sample_xyz;
  auto* sample = app.add_subcommand("sample", "Print the interpolated vector of FIELD at X Y Z");
  sample->add_option("FIELD", sample_field, "Field spec, e.g. builtin:tornado?res=96&time=0")->required();
  sample->add_option("XYZ", sample_xyz, "World coordinates")->expected(3)->required();

  std::string cmp_a, cmp_b;
  bool cmp_json = false;
  auto* compare = app.add_subcommand("compare", "Compare two images: rmse, psnr (dB), max_abs, differing_fraction");
  compare->add_option("A", cmp_a, "First image")->required();
  compare->add_option("B", cmp_b, "Second image")->required();
  compare->add_flag("--json", cmp_json, "Print JSON");

  TraceArgs trace_args;
  auto* trace = add_trace_command(app, trace_args);

  std::string ref_manifest, ref_out, ref_size;
  double ref_step = 0;
  auto* reference = app.add_subcommand("reference", "Render an exported scene (manifest.json) with the reference ray caster");
  reference->add_option("MANIFEST", ref_manifest, "manifest.json of an exported scene")->required();
  reference->add_option("--out", ref_out, "Output image (.png or .exr)")->required();
  reference->add_option("--size", ref_size, "Image size WxH (default: the manifest's)");
  reference->add_option("--step", ref_step, "Volume ray-march step in voxels (default: the manifest's)");

  std::string accuracy_out = "flowscene-accuracy";
  int accuracy_seeds = 256;
  auto* accuracy = app.add_subcommand("accuracy", "Error against run time: every integrator on fields with known answers");
  accuracy->add_option("--out", accuracy_out, "Folder for accuracy.json and accuracy.svg")->capture_default_str();
  accuracy->add_option("--seeds", accuracy_seeds, "Curves per field")->capture_default_str();
  std::string accuracy_scene, accuracy_backends = "reference", accuracy_size;
  accuracy->add_option("--render", accuracy_scene,
                       "Instead of tracing: sweep the rendering settings of this scene (the ray-march step; Blender's "
                       "samples) against each renderer's converged image");
  accuracy->add_option("--backends", accuracy_backends, "With --render: reference, blender, povray")->capture_default_str();
  accuracy->add_option("--size", accuracy_size, "With --render: image size WxH (default: the scene's)");

  HistogramArgs histogram_args;
  auto* histogram = add_histogram_command(app, histogram_args);

  std::string info_field;
  auto* info = app.add_subcommand("info", "Describe a field");
  info->add_option("FIELD", info_field, "Field spec")->required();

  std::string convert_field, convert_out;
  auto* convert = app.add_subcommand(
      "convert", "Write FIELD to a file: .vti, .vtr, .vtk, .vdb or .raw (+ .raw.json); curvilinear grids: .vts or .vtk");
  convert->add_option("FIELD", convert_field, "Field spec: a built-in or a file")->required();
  convert->add_option("OUT", convert_out, "Output file; the extension picks the format")->required();

  std::string appearance_name, appearance_out;
  int appearance_stripes = 16, appearance_size = 256;
  auto* appearance = app.add_subcommand(
      "appearance", "Write a built-in appearance texture of trace volumes (lic, streamtube, strokes, cones) to edit or reuse");
  appearance->add_option("NAME", appearance_name, "lic, streamtube, strokes or cones")->required();
  appearance->add_option("OUT", appearance_out, "Output image: .png (sRGB) or .exr (linear)")->required();
  appearance->add_option("--stripes", appearance_stripes, "Stripes across u (one per streamline identifier)")
      ->capture_default_str();
  appearance->add_option("--size", appearance_size, "Texels per side of a slice")->capture_default_str();

  try {
    app.parse(argc, argv);
  } catch (const CLI::CallForHelp& e) {
    return app.exit(e);
  } catch (const CLI::CallForAllHelp& e) {
    return app.exit(e);
  } catch (const CLI::ParseError& e) {
    // One line, like every other error; `--help` has the details.
    std::cerr << "flowscene: " << one_line(e.what()) << " (see flowscene --help)\n";
    return 2;
  }
  std::optional<tbb::global_control> thread_limit;
  // Past a thousand, TBB's per-thread bookkeeping alone ran out of memory.
  if (threads < 0 || threads > 1024) throw UsageError("--threads must be in 0..1024 (0: all cores)");
  if (threads > 0) thread_limit.emplace(tbb::global_control::max_allowed_parallelism, std::size_t(threads));

  if (*demo) return run_render(parse_scene(demo_scene_text(), "<demo scene>"), make_request(demo_args));
  if (*render) {
    RenderRequest request = make_request(render_args);
    request.frames = frames;
    return run_render(load_scene_file(scene_file), request);
  }
  if (*plan) {
    const SceneSpec spec =
        plan_file == "demo" ? parse_scene(demo_scene_text(), "<demo scene>") : load_scene_file(plan_file);
    const Plan p = plan_scene(spec);
    if (plan_files_only)
      for (const auto& f : p.files()) std::cout << f << "\n";
    else
      std::cout << format_plan(p);
    return 0;
  }
  if (*exp) {
    RenderRequest r;
    r.out_dir = export_out;
    r.export_only = true;
    return run_render(load_scene_file(export_file), r);
  }
  if (*sample) {
    auto field = load_field(parse_field_spec(sample_field));
    Point3 p{parse_double(sample_xyz[0], "X"), parse_double(sample_xyz[1], "Y"), parse_double(sample_xyz[2], "Z")};
    Sample s = field->sample(p);
    if (s.status == SampleStatus::outside)
      throw RunError(sample_field + ": point (" + sample_xyz[0] + ", " + sample_xyz[1] + ", " + sample_xyz[2] +
                     ") is outside the domain");
    std::printf("%.9g %.9g %.9g\n", s.v.x, s.v.y, s.v.z);
    return 0;
  }
  if (*compare) {
    Image a = read_image(cmp_a);
    Image b = read_image(cmp_b);
    ImageMetrics m = compare_images(a, b);
    if (cmp_json) {
      nlohmann::ordered_json j;
      j["rmse"] = m.rmse;
      j["psnr"] = std::isfinite(m.psnr) ? m.psnr : 999.0;
      j["max_abs"] = m.max_abs;
      j["differing_fraction"] = m.differing_fraction;
      std::cout << j.dump(2) << "\n";
    } else {
      std::printf("rmse %.6g\npsnr %.3f dB\nmax_abs %.6g\ndiffering_fraction %.6g\n", m.rmse,
                  std::isfinite(m.psnr) ? m.psnr : 999.0, m.max_abs, m.differing_fraction);
    }
    return 0;
  }
  if (*trace) return run_trace(trace_args);
  if (*accuracy) {
    if (accuracy_scene.empty()) return run_accuracy(accuracy_out, accuracy_seeds);
    RenderAccuracyRequest r;
    r.out_dir = accuracy_out;
    r.backends = parse_backends(accuracy_backends);
    if (!accuracy_size.empty()) parse_size(accuracy_size, r.width, r.height);
    return run_render_accuracy(load_scene_file(accuracy_scene), r);
  }
  if (*histogram) return run_histogram(histogram_args);
  if (*reference) {
    ReferenceOptions options;
    if (!ref_size.empty()) parse_size(ref_size, options.width, options.height);
    options.step_voxels = ref_step;
    ProgressCallback progress = terminal_progress();
    ReferenceStats stats;
    Image image = render_reference(ref_manifest, options, &stats, progress);
    finish_progress_line();
    write_image(ref_out, image);
    std::printf("reference: load %.3f s, build %.3f s, render %.3f s, %lld rays\n", stats.load_seconds,
                stats.build_seconds, stats.render_seconds, stats.rays);
    if (read_manifest(ref_manifest).render.print_inverted && std::filesystem::path(ref_out).extension() == ".png")
      invert_png_for_print(ref_out);
    return 0;
  }
  if (*info) {
    FieldSpec spec = parse_field_spec(info_field);
    if (!spec.builtin) {
      std::cout << describe_field_file(spec.name, spec.options);
      return 0;
    }
    auto field = load_field(spec);
    std::cout << field->describe() << "\n";
    return 0;
  }
  if (*appearance) {
    const AppearanceTexture t = builtin_appearance(appearance_name, appearance_stripes, appearance_size);
    write_image(appearance_out, t.image);
    std::cout << appearance_out << ": " << t.image.width << " x " << t.image.height << ", " << t.slices
              << (t.slices == 1 ? " slice" : " slices (give appearance_slices = " + std::to_string(t.slices) + ")")
              << ", " << t.stripes << " stripes\n";
    return 0;
  }
  if (*convert) {
    auto field = load_field(parse_field_spec(convert_field));
    write_field_file(*field, convert_out);
    return 0;
  }
  return 2;
}

}  // namespace
}  // namespace flowscene

int main(int argc, char** argv) {
  try {
    return flowscene::run(argc, argv);
  } catch (const flowscene::UsageError& e) {
    std::cerr << "flowscene: " << flowscene::one_line(e.what()) << "\n";
    return 2;
  } catch (const std::exception& e) {
    std::cerr << "flowscene: " << flowscene::one_line(e.what()) << "\n";
    return 1;
  }
}

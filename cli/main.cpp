// flowscene: the command line (DESIGN.md, "Command line"). Each subcommand parses
// its options here and calls the library; only this file maps exceptions to exit
// codes: 0 success, 1 failure at run time, 2 bad usage.
#include "field/field_spec.h"
#include "progress_bar.h"
#include "render/compare.h"
#include "render/image.h"
#include "render/raycaster.h"
#include "render_pipeline.h"
#include "scene/scene_spec.h"
#include "trace/rk4.h"
#include "trace/seeding.h"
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


// `flowscene trace`: streamlines of a field to CSV, with a JSON report.
int run_trace(const std::string& field_text, const std::string& random, const std::string& rake, double step,
              int max_steps, double max_length, double min_speed, const std::string& out, const std::string& report) {
  auto field = load_field(parse_field_spec(field_text));
  std::vector<Point3> seeds;
  if (!rake.empty()) {
    // X0,Y0,Z0:X1,Y1,Z1:N
    std::vector<std::string> parts;
    std::stringstream ss(rake);
    for (std::string p; std::getline(ss, p, ':');) parts.push_back(p);
    if (parts.size() != 3) throw UsageError("--rake: expected X0,Y0,Z0:X1,Y1,Z1:N, got '" + rake + "'");
    auto point = [&](const std::string& s) {
      std::vector<double> v;
      std::stringstream ps(s);
      for (std::string c; std::getline(ps, c, ',');) v.push_back(parse_double(c, "--rake coordinate"));
      if (v.size() != 3) throw UsageError("--rake: a point needs 3 coordinates, got '" + s + "'");
      return Point3{v[0], v[1], v[2]};
    };
    double n = parse_double(parts[2], "--rake count");
    if (n < 1 || n > 1e7 || n != std::floor(n)) throw UsageError("--rake: count must be a whole number in 1..1e7");
    seeds = seed_rake(point(parts[0]), point(parts[1]), int(n));
  } else {
    std::string count_text = random.empty() ? "16" : random, seed_text = "1";
    if (auto c = count_text.find(':'); c != std::string::npos)
      seed_text = count_text.substr(c + 1), count_text = count_text.substr(0, c);
    double n = parse_double(count_text, "--random count"), s = parse_double(seed_text, "--random seed");
    if (n < 1 || n > 1e7 || n != std::floor(n)) throw UsageError("--random: count must be a whole number in 1..1e7");
    seeds = seed_random_box(field->bounds(), int(n), std::uint64_t(s));
  }
  TraceParams params;
  params.step = step;
  params.max_steps = max_steps;
  params.max_length = max_length;
  params.min_speed = min_speed;
  if (!(step > 0)) throw UsageError("--step must be positive");

  auto t0 = std::chrono::steady_clock::now();
  TraceStats stats;
  ProgressCallback progress = terminal_progress();
  CurveSet curves = trace_rk4_all(*field, seeds, params, &stats, progress);
  finish_progress_line();
  double seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();

  std::ostringstream csv;
  csv << "curve,x,y,z,arclength,speed\n";
  char line[256];
  for (std::size_t c = 0; c < curves.curves(); ++c)
    for (std::size_t i = curves.begin(c); i < curves.end(c); ++i) {
      const Point3& p = curves.positions[i];
      std::snprintf(line, sizeof line, "%zu,%.9g,%.9g,%.9g,%.9g,%.9g\n", c, p.x, p.y, p.z, curves.arc_length[i],
                    curves.speed[i]);
      csv << line;
    }
  write_file_atomic(out, csv.str());
  if (!report.empty()) {
    nlohmann::ordered_json r;
    r["curves"] = curves.curves();
    r["points"] = curves.points();
    r["steps"] = stats.steps;
    r["rejected_steps"] = 0;
    r["evaluations"] = stats.evaluations;
    r["seconds"] = seconds;
    r["threads"] = tbb::global_control::active_value(tbb::global_control::max_allowed_parallelism);
    nlohmann::ordered_json term;
    for (int t = 0; t < termination_count; ++t) term[to_string(Termination(t))] = 0;
    for (auto t : curves.termination) term[to_string(t)] = term[to_string(t)].get<int>() + 1;
    r["termination"] = term;
    write_file_atomic(report, r.dump(2) + "\n");
  }
  return 0;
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
  render->add_option("--frames", frames, "Animation frames (not available yet)");
  add_render_options(render, render_args, "flowscene-out");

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

  std::string trace_field, trace_random, trace_rake, trace_out, trace_report;
  double trace_step = 0.01, trace_max_length = 1e30, trace_min_speed = 1e-8;
  int trace_max_steps = 2000;
  auto* trace = app.add_subcommand("trace", "Trace streamlines (RK4) and write them as CSV");
  trace->add_option("FIELD", trace_field, "Field spec")->required();
  trace->add_option("--random", trace_random, "N[:SEED] seeds uniformly in the domain");
  trace->add_option("--rake", trace_rake, "X0,Y0,Z0:X1,Y1,Z1:N seeds along a line");
  trace->add_option("--step", trace_step, "RK4 step, world units of arc length")->capture_default_str();
  trace->add_option("--max-steps", trace_max_steps, "Steps per curve")->capture_default_str();
  trace->add_option("--max-length", trace_max_length, "Arc length per curve, world units");
  trace->add_option("--min-speed", trace_min_speed, "Speed below which a curve stops")->capture_default_str();
  trace->add_option("--out", trace_out, "Output .csv (columns curve,x,y,z,arclength,speed)")->required();
  trace->add_option("--report", trace_report, "Report .json");

  std::string ref_manifest, ref_out, ref_size;
  double ref_step = 0;
  auto* reference = app.add_subcommand("reference", "Render an exported scene (manifest.json) with the reference ray caster");
  reference->add_option("MANIFEST", ref_manifest, "manifest.json of an exported scene")->required();
  reference->add_option("--out", ref_out, "Output image (.png or .exr)")->required();
  reference->add_option("--size", ref_size, "Image size WxH (default: the manifest's)");
  reference->add_option("--step", ref_step, "Volume ray-march step in voxels (default: the manifest's)");

  std::string info_field;
  auto* info = app.add_subcommand("info", "Describe a field");
  info->add_option("FIELD", info_field, "Field spec")->required();

  try {
    app.parse(argc, argv);
  } catch (const CLI::CallForHelp& e) {
    return app.exit(e);
  } catch (const CLI::CallForAllHelp& e) {
    return app.exit(e);
  } catch (const CLI::ParseError& e) {
    // One line, like every other error; `--help` has the details.
    std::cerr << "flowscene: " << e.what() << " (see flowscene --help)\n";
    return 2;
  }
  std::optional<tbb::global_control> thread_limit;
  if (threads < 0) throw UsageError("--threads must be >= 0");
  if (threads > 0) thread_limit.emplace(tbb::global_control::max_allowed_parallelism, std::size_t(threads));

  if (*demo) return run_render(parse_scene(demo_scene_text(), "<demo scene>"), make_request(demo_args));
  if (*render) {
    if (frames != 0) throw UsageError("--frames: animation is not available yet");
    return run_render(load_scene_file(scene_file), make_request(render_args));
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
  if (*trace)
    return run_trace(trace_field, trace_random, trace_rake, trace_step, trace_max_steps, trace_max_length,
                     trace_min_speed, trace_out, trace_report);
  if (*reference) {
    ReferenceOptions options;
    if (!ref_size.empty()) parse_size(ref_size, options.width, options.height);
    if (ref_step < 0) throw UsageError("--step must be positive");
    options.step_voxels = ref_step;
    ProgressCallback progress = terminal_progress();
    Image image = render_reference(ref_manifest, options, nullptr, progress);
    finish_progress_line();
    write_image(ref_out, image);
    return 0;
  }
  if (*info) {
    auto field = load_field(parse_field_spec(info_field));
    std::cout << field->describe() << "\n";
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
    std::cerr << "flowscene: " << e.what() << "\n";
    return 2;
  } catch (const std::exception& e) {
    std::cerr << "flowscene: " << e.what() << "\n";
    return 1;
  }
}

#include "trace_command.h"

#include "exporters/curve_writers.h"
#include "field/field_spec.h"
#include "progress_bar.h"
#include "trace/accuracy.h"
#include "trace/evenly_spaced.h"
#include "trace/seeding.h"
#include "trace/streamlines.h"
#include "util/errors.h"
#include "util/parse_number.h"
#include "util/write_file.h"

#include <CLI/CLI.hpp>
#include <nlohmann/json.hpp>
#include <tbb/global_control.h>

#include <chrono>
#include <cmath>
#include <sstream>

namespace flowscene {

CLI::App* add_trace_command(CLI::App& app, TraceArgs& a) {
  auto* t = app.add_subcommand("trace", "Trace streamlines and write them as CSV or .vtp");
  t->add_option("FIELD", a.field, "Field spec, e.g. builtin:tornado?res=96 or a file")->required();
  auto* seeds = t->add_option("--seeds", a.seeds_csv, "Seed points from a CSV file (x,y,z per line)");
  auto* rake = t->add_option("--rake", a.rake, "X0,Y0,Z0:X1,Y1,Z1:N seeds along a line");
  auto* grid = t->add_option("--grid", a.grid, "NX,NY,NZ cell-centred seed lattice over the domain (NZ=1: a plane)");
  auto* random = t->add_option("--random", a.random, "N[:SEED] seeds uniformly in the domain");
  auto* evenly = t->add_option("--evenly", a.evenly, "DSEP: evenly spaced 3D placement, separation in world units");
  for (auto* o : {seeds, rake, grid, random, evenly})
    for (auto* other : {seeds, rake, grid, random, evenly})
      if (o != other) o->excludes(other);
  t->add_option("--integrator", a.integrator, "euler | rk4 | dopri5 | cellface")->capture_default_str();
  t->add_option("--step", a.step, "Step (world units of arc length; dopri5: first step)")->capture_default_str();
  t->add_option("--rtol", a.rtol, "dopri5 relative tolerance")->capture_default_str();
  t->add_option("--atol", a.atol, "dopri5 absolute tolerance, world units")->capture_default_str();
  t->add_option("--max-steps", a.max_steps, "Steps per direction")->capture_default_str();
  t->add_option("--max-length", a.max_length, "Arc length per direction, world units");
  t->add_option("--min-speed", a.min_speed, "Speed below which a curve stops")->capture_default_str();
  t->add_option("--direction", a.direction, "forward | backward | both")->capture_default_str();
  t->add_option("--parametrization", a.parametrization, "arclength (geometric) | time")->capture_default_str();
  t->add_option("--out", a.out, "curves.csv, curves.vtp, or a folder (gets both)")->required();
  t->add_option("--report", a.report, "Report .json");
  t->add_flag("--error-estimate", a.error_estimate,
              "Estimate each curve's global error against a second trace at tolerance 1e-10 (dopri5)");
  return t;
}

namespace {

Point3 parse_point(const std::string& s, const std::string& what) {
  const auto v = parse_triple(s, what);
  return {v[0], v[1], v[2]};
}

int parse_count(const std::string& s, const std::string& what, double max) {
  double n = parse_double(s, what);
  if (n < 1 || n > max || n != std::floor(n))
    throw UsageError(what + ": expected a whole number in 1.." + std::to_string(long(max)) + ", got '" + s + "'");
  return int(n);
}

std::vector<Point3> make_seeds(const TraceArgs& a, const Field& field) {
  if (!a.seeds_csv.empty()) return read_seeds_csv(a.seeds_csv);
  if (!a.rake.empty()) {
    std::vector<std::string> parts;
    std::stringstream ss(a.rake);
    for (std::string p; std::getline(ss, p, ':');) parts.push_back(p);
    if (parts.size() != 3) throw UsageError("--rake: expected X0,Y0,Z0:X1,Y1,Z1:N, got '" + a.rake + "'");
    return seed_rake(parse_point(parts[0], "--rake"), parse_point(parts[1], "--rake"),
                     parse_count(parts[2], "--rake count", 1e7));
  }
  if (!a.grid.empty()) {
    std::vector<int> n;
    std::stringstream ss(a.grid);
    for (std::string p; std::getline(ss, p, ',');) n.push_back(parse_count(p, "--grid", 1e4));
    if (n.size() != 3) throw UsageError("--grid: expected NX,NY,NZ, got '" + a.grid + "'");
    if (double(n[0]) * n[1] * n[2] > 1e7) throw UsageError("--grid: more than 1e7 seeds");
    return seed_grid(field.bounds(), n[0], n[1], n[2]);
  }
  std::string count = a.random.empty() ? "16" : a.random, seed = "1";
  if (auto c = count.find(':'); c != std::string::npos) seed = count.substr(c + 1), count = count.substr(0, c);
  double s = parse_double(seed, "--random seed");
  if (s < 0 || s != std::floor(s)) throw UsageError("--random: SEED must be a whole number >= 0");
  return seed_random_box(field.bounds(), parse_count(count, "--random count", 1e7), std::uint64_t(s));
}

TraceParams make_params(const TraceArgs& a) {
  TraceParams p;
  p.integrator = parse_integrator(a.integrator);
  if (a.direction == "forward") p.direction = TraceDirection::forward;
  else if (a.direction == "backward") p.direction = TraceDirection::backward;
  else if (a.direction == "both") p.direction = TraceDirection::both;
  else throw UsageError("--direction: expected forward, backward or both, got '" + a.direction + "'");
  if (a.parametrization == "arclength") p.parametrization = Parametrization::arc_length;
  else if (a.parametrization == "time") p.parametrization = Parametrization::time;
  else throw UsageError("--parametrization: expected arclength or time, got '" + a.parametrization + "'");
  if (!(a.step > 0)) throw UsageError("--step must be positive");
  if (!(a.rtol > 0 && a.rtol < 1)) throw UsageError("--rtol must be in (0, 1)");
  if (!(a.atol >= 0)) throw UsageError("--atol must be >= 0");
  if (a.max_steps < 1) throw UsageError("--max-steps must be at least 1");
  if (!(a.max_length > 0)) throw UsageError("--max-length must be positive");
  if (!(a.min_speed >= 0)) throw UsageError("--min-speed must be >= 0");
  p.step = a.step;
  p.rtol = a.rtol;
  p.atol = a.atol;
  p.max_steps = a.max_steps;
  p.max_length = a.max_length;
  p.min_speed = a.min_speed;
  return p;
}

}  // namespace

int run_trace(const TraceArgs& a) {
  auto field = load_field(parse_field_spec(a.field));
  TraceParams params = make_params(a);
  const auto ext = std::filesystem::path(a.out).extension().string();
  const bool to_dir = ext != ".csv" && ext != ".vtp";

  auto t0 = std::chrono::steady_clock::now();
  TraceStats stats;
  ProgressCallback progress = terminal_progress();
  CurveSet curves;
  std::vector<Point3> seeds;
  if (!a.evenly.empty()) {
    EvenlySpacedParams placement;
    placement.d_sep = parse_double(a.evenly, "--evenly");
    curves = trace_evenly_spaced(*field, params, placement, &stats, progress);
    seeds = curves.seeds;
  } else {
    seeds = make_seeds(a, *field);
    curves = trace_streamlines(*field, seeds, params, &stats, progress);
  }
  finish_progress_line();
  const double seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();

  std::vector<double> errors;
  double error_seconds = 0;
  if (a.error_estimate) {
    auto t1 = std::chrono::steady_clock::now();
    TraceParams ref = params;
    ref.integrator = Integrator::dopri5;
    ref.rtol = 1e-10;
    ref.atol = 1e-12;
    ref.max_steps = std::max(params.max_steps, 1) * 64;
    // Dense output every 1/50 cell: the linear interpolation between reference
    // points must not add its own chord error (h^2 kappa / 8) to the estimate.
    ref.output_spacing = 0.02 * field->cell_size(field->bounds().center());
    // The reference follows each curve as it was traced (same seeds, same lengths).
    std::vector<Point3> ref_seeds = curves.seeds;
    CurveSet reference = trace_streamlines(*field, ref_seeds, ref);
    errors = compare_at_equal_arc_length(curves, reference).per_curve_max;
    error_seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t1).count();
  }

  if (to_dir) {
    std::filesystem::path dir(a.out);
    write_curves_csv(dir / "curves.csv", curves);
    write_curves_vtp(dir / "curves.vtp", curves, errors.empty() ? nullptr : &errors);
  } else if (ext == ".csv") {
    write_curves_csv(a.out, curves);
  } else {
    write_curves_vtp(a.out, curves, errors.empty() ? nullptr : &errors);
  }

  if (!a.report.empty()) {
    nlohmann::ordered_json r;
    r["field"] = a.field;
    r["integrator"] = to_string(params.integrator);
    r["curves"] = curves.curves();
    r["points"] = curves.points();
    r["steps"] = stats.steps;
    r["rejected_steps"] = stats.rejected_steps;
    r["evaluations"] = stats.evaluations;
    r["seconds"] = seconds;
    r["threads"] = tbb::global_control::active_value(tbb::global_control::max_allowed_parallelism);
    // Both ends of every curve are counted; a forward-only curve's start is its seed.
    nlohmann::ordered_json term;
    for (int t = 0; t < termination_count; ++t)
      if (Termination(t) != Termination::seed) term[to_string(Termination(t))] = 0;
    for (std::size_t c = 0; c < curves.curves(); ++c)
      for (Termination t : {curves.termination[c], curves.termination_start[c]})
        if (t != Termination::seed) term[to_string(t)] = term[to_string(t)].get<long long>() + 1;
    r["termination"] = term;
    if (a.error_estimate) {
      double max_e = 0, mean_e = 0;
      for (double e : errors) max_e = std::max(max_e, e), mean_e += e;
      if (!errors.empty()) mean_e /= double(errors.size());
      r["error_estimate"] = {{"method", "distance at equal arc length to a dopri5 trace at rtol 1e-10"},
                             {"max_error", max_e},
                             {"mean_error", mean_e},
                             {"seconds", error_seconds},
                             {"per_curve", errors}};
    }
    write_file_atomic(a.report, r.dump(2) + "\n");
  }
  return 0;
}

}  // namespace flowscene

#include "accuracy_command.h"

#include "exporters/svg_plot.h"
#include "progress_bar.h"
#include "trace/accuracy.h"
#include "util/errors.h"
#include "util/write_file.h"

#include <nlohmann/json.hpp>

#include <cstdio>
#include <filesystem>
#include <iostream>
#include <map>

namespace flowscene {

int run_accuracy(const std::string& out_dir, int seeds) {
  if (seeds < 1 || seeds > 100000) throw UsageError("--seeds must be in 1..100000");
  AccuracyOptions options;
  options.seeds = seeds;
  ProgressCallback progress = terminal_progress();
  std::vector<AccuracyRow> rows = run_trace_accuracy(options, progress);
  finish_progress_line();

  nlohmann::ordered_json j;
  j["description"] =
      "Tracing error against run time. rotation and helix: distance to the exact curve at equal arc length; "
      "abc (48^3 grid), abc (analytic, the formula) and tornado (64^3 grid): distance to a dopri5 trace at rtol "
      "1e-12 on the same field, interpolated by cubic Hermite pieces; clipped segments at the domain boundary are "
      "left out. Errors in world units.";
  j["seeds_per_field"] = seeds;
  j["rows"] = nlohmann::ordered_json::array();
  for (const auto& r : rows)
    j["rows"].push_back({{"field", r.field},
                         {"integrator", r.integrator},
                         {"setting", r.setting},
                         {"max_error", r.max_error},
                         {"mean_error", r.mean_error},
                         {"evaluations", r.evaluations},
                         {"steps", r.steps},
                         {"seconds", r.seconds}});
  // dopri5 against RK4 at equal error (max and mean), for each field and tolerance.
  j["comparisons"] = nlohmann::ordered_json::array();
  for (const auto& r : rows) {
    if (r.integrator.rfind("dopri5", 0) != 0) continue;
    for (bool mean : {false, true}) {
      const double e = mean ? r.mean_error : r.max_error;
      const double rk4 = rk4_evaluations_for_error(rows, r.field, e, mean);
      if (rk4 <= 0) continue;
      j["comparisons"].push_back({{"field", r.field},
                                  {"dopri5", r.integrator + " " + r.setting},
                                  {"metric", mean ? "mean_error" : "max_error"},
                                  {"error", e},
                                  {"dopri5_evaluations", r.evaluations},
                                  {"rk4_evaluations_for_same_error", rk4},
                                  {"ratio_dopri5_over_rk4", double(r.evaluations) / rk4}});
    }
  }

  std::vector<PlotPanel> panels;
  std::map<std::string, std::size_t> panel_of;
  for (const auto& r : rows) {
    if (!panel_of.count(r.field)) {
      panel_of[r.field] = panels.size();
      panels.push_back({r.field, {}});
    }
    auto& series = panels[panel_of[r.field]].series;
    auto it = std::find_if(series.begin(), series.end(), [&](const auto& s) { return s.label == r.integrator; });
    if (it == series.end()) series.push_back({r.integrator, {}}), it = series.end() - 1;
    it->points.push_back({r.seconds, r.max_error});
  }
  const std::filesystem::path dir(out_dir);
  write_file_atomic(dir / "accuracy.json", j.dump(2) + "\n");
  write_file_atomic(dir / "accuracy.svg",
                    loglog_svg("flowscene tracing: max error against run time (" + std::to_string(seeds) + " curves)",
                               panels, "seconds (wall clock, best of 3)", "max error (world units)"));

  std::printf("%-15s %-9s %-14s %12s %12s %12s %10s\n", "field", "method", "setting", "max_error", "mean_error",
              "evaluations", "seconds");
  for (const auto& r : rows)
    std::printf("%-15s %-9s %-14s %12.3e %12.3e %12lld %10.4f\n", r.field.c_str(), r.integrator.c_str(),
                r.setting.c_str(), r.max_error, r.mean_error, r.evaluations, r.seconds);
  std::cout << "wrote " << (dir / "accuracy.json").string() << " and " << (dir / "accuracy.svg").string() << "\n";
  return 0;
}

}  // namespace flowscene

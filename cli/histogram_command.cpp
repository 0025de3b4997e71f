#include "histogram_command.h"

#include "exporters/svg_plot.h"
#include "field/field_spec.h"
#include "progress_bar.h"
#include "util/errors.h"
#include "util/parse_number.h"
#include "util/write_file.h"
#include "volume/quantity_volume.h"

#include <nlohmann/json.hpp>

#include <algorithm>
#include <cstdio>
#include <filesystem>
#include <iostream>

namespace flowscene {

CLI::App* add_histogram_command(CLI::App& app, HistogramArgs& a) {
  auto* cmd = app.add_subcommand("histogram", "Distribution of a derived quantity over the field's voxels");
  cmd->add_option("FIELD", a.field, "Field spec: a built-in or a file")->required();
  cmd->add_option("--quantity", a.quantity,
                  "speed, vorticity_magnitude, helicity, divergence, q_criterion, lambda2 or perturbation_speed")
      ->capture_default_str();
  cmd->add_option("--bins", a.bins, "Equal-width bins between the smallest and largest value")->capture_default_str();
  cmd->add_option("--voxel-size", a.voxel_size, "Sampling lattice spacing, world units (default: 64 along the longest side)");
  cmd->add_option("--out", a.out, "Write the bar chart here (.svg) and the numbers beside it (.json)");
  cmd->add_option("--free-stream", a.free_stream, "VX,VY,VZ for perturbation_speed (default: the mean over the faces)");
  return cmd;
}

int run_histogram(const HistogramArgs& a) {
  const Quantity q = parse_quantity(a.quantity);
  if (a.bins < 1 || a.bins > 100000) throw UsageError("--bins must be in 1..100000");
  if (a.voxel_size < 0) throw UsageError("--voxel-size must be positive");
  if (!a.out.empty() && std::filesystem::path(a.out).extension() != ".svg")
    throw UsageError("--out must name an .svg file");
  std::optional<Vec3> free_stream;
  if (!a.free_stream.empty()) {
    const auto v = parse_triple(a.free_stream, "--free-stream");
    free_stream = Vec3{v[0], v[1], v[2]};
  }
  auto field = load_field(parse_field_spec(a.field));
  const Vec3 e = field->bounds().extent();
  const double voxel = a.voxel_size > 0 ? a.voxel_size : std::max({e.x, e.y, e.z}) / 64;
  QuantityVolume vol = sample_quantity_volume(*field, q, voxel, free_stream, terminal_progress());
  finish_progress_line();
  Histogram h = histogram_of(vol, a.bins);

  std::printf("%s of %s: %lld voxels (%dx%dx%d lattice, voxel %g), min %.6g, max %.6g\n", to_string(q),
              a.field.c_str(), h.samples, vol.lattice.nx, vol.lattice.ny, vol.lattice.nz, voxel, vol.min, vol.max);
  const double width = (h.hi - h.lo) / a.bins;
  for (std::size_t b = 0; b < h.counts.size(); ++b)
    std::printf("%14.6g %14.6g %12lld\n", h.lo + b * width, h.lo + (b + 1) * width, h.counts[b]);
  if (!a.out.empty()) {
    const std::string title = std::string(to_string(q)) + " of " + a.field;
    write_file_atomic(a.out, histogram_svg(title, h.lo, h.hi, h.counts, to_string(q)));
    nlohmann::ordered_json j;
    j["field"] = a.field;
    j["quantity"] = to_string(q);
    j["voxel_size"] = voxel;
    j["samples"] = h.samples;
    j["min"] = vol.min;
    j["max"] = vol.max;
    if (q == Quantity::perturbation_speed) j["free_stream"] = {vol.free_stream.x, vol.free_stream.y, vol.free_stream.z};
    j["bin_edges"] = nlohmann::ordered_json::array();
    for (int b = 0; b <= a.bins; ++b) j["bin_edges"].push_back(h.lo + b * width);
    j["counts"] = h.counts;
    std::filesystem::path json = a.out;
    json.replace_extension(".json");
    write_file_atomic(json, j.dump(2) + "\n");
    std::cout << "wrote " << a.out << " and " << json.string() << "\n";
  }
  return 0;
}

}  // namespace flowscene

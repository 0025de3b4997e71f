// `flowscene histogram FIELD --quantity Q`: the distribution of a derived quantity
// over the field's voxels, printed as a table and written as an SVG bar chart and
// JSON, to guide transfer-function design (seed 002 asks for exactly this tool).
#pragma once

#include <CLI/CLI.hpp>

#include <string>

namespace flowscene {

struct HistogramArgs {
  std::string field;
  std::string quantity = "speed";
  int bins = 32;
  double voxel_size = 0;  // world units; 0: 64 voxels along the longest side
  std::string out;        // .svg plot; a .json beside it holds the numbers
  std::string free_stream;  // "vx,vy,vz" for perturbation_speed
};

CLI::App* add_histogram_command(CLI::App& app, HistogramArgs& args);
int run_histogram(const HistogramArgs& args);

}  // namespace flowscene

// Log-log line charts as standalone SVG: the work-precision plots of
// `flowscene accuracy`, readable in any browser or image viewer.
#pragma once

#include <string>
#include <utility>
#include <vector>

namespace flowscene {

struct PlotSeries {
  std::string label;
  std::vector<std::pair<double, double>> points;  // (x, y), both > 0; others are skipped
};

struct PlotPanel {
  std::string title;
  std::vector<PlotSeries> series;
};

// Panels laid out `columns` wide, each with decade grid lines, axis labels and a
// legend; series keep their colour across panels (by position).
std::string loglog_svg(const std::string& title, const std::vector<PlotPanel>& panels, const std::string& x_label,
                       const std::string& y_label, int columns = 2);

}  // namespace flowscene

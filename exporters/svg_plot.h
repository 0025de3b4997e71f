// Charts as standalone SVG, readable in any browser or image viewer: the
// work-precision plots of `flowscene accuracy` and the histograms of
// `flowscene histogram`.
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

// A histogram as a bar chart with a linear x axis over [lo, hi] and a log-scaled
// count axis (CFD distributions span decades); empty bins draw nothing.
std::string histogram_svg(const std::string& title, double lo, double hi, const std::vector<long long>& counts,
                          const std::string& x_label);

}  // namespace flowscene

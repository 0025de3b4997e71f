#include "shape/transfer_function.h"

#include "shape/colormap.h"

#include <algorithm>
#include <cmath>

namespace flowscene {

bool is_diverging_colormap(const std::string& name) { return name == "coolwarm" || name == "cyan_yellow_magenta"; }

std::vector<std::array<double, 2>> default_opacity(const std::string& colormap) {
  if (is_diverging_colormap(colormap)) return {{0.0, 1.0}, {0.5, 0.0}, {1.0, 1.0}};
  return {{0.0, 0.0}, {1.0, 1.0}};
}

double opacity_at(const std::vector<std::array<double, 2>>& points, double t) {
  if (points.empty()) return t;
  if (t <= points.front()[0]) return points.front()[1];
  for (std::size_t i = 1; i < points.size(); ++i)
    if (t <= points[i][0]) {
      const double span = points[i][0] - points[i - 1][0];
      const double f = span > 0 ? (t - points[i - 1][0]) / span : 1.0;
      return points[i - 1][1] + f * (points[i][1] - points[i - 1][1]);
    }
  return points.back()[1];
}

Rgb color_at(const ColorPoints& points, double t) {
  if (t <= points.front()[0]) return {points.front()[1], points.front()[2], points.front()[3]};
  for (std::size_t i = 1; i < points.size(); ++i)
    if (t <= points[i][0]) {
      const double span = points[i][0] - points[i - 1][0];
      const double f = span > 0 ? (t - points[i - 1][0]) / span : 1.0;
      Rgb c;
      for (int k = 0; k < 3; ++k) c[k] = points[i - 1][k + 1] + f * (points[i][k + 1] - points[i - 1][k + 1]);
      return c;
    }
  return {points.back()[1], points.back()[2], points.back()[3]};
}

TransferTable make_transfer_table(const std::string& colormap, const std::vector<std::array<double, 2>>& opacity,
                                  const ColorPoints& colors) {
  // Every opacity and colour point is an entry (so both are exact); evenly spaced
  // entries fill in for the colormap, dropping those nearest an opacity point
  // while there are more than 32.
  std::vector<double> must{0.0, 1.0};
  for (const auto& p : opacity) must.push_back(p[0]);
  for (const auto& c : colors) must.push_back(c[0]);
  std::sort(must.begin(), must.end());
  must.erase(std::unique(must.begin(), must.end(), [](double a, double b) { return std::fabs(a - b) < 1e-9; }),
             must.end());
  std::vector<double> fill;
  for (int k = 1; k < 24; ++k) {
    const double t = k / 24.0;
    const double nearest = std::fabs(*std::min_element(must.begin(), must.end(), [&](double a, double b) {
                                       return std::fabs(a - t) < std::fabs(b - t);
                                     }) - t);
    if (nearest > 1e-3) fill.push_back(t);
  }
  while (must.size() + fill.size() > TransferTable::max_entries) {
    auto worst = std::min_element(fill.begin(), fill.end(), [&](double a, double b) {
      auto gap = [&](double x) {
        double g = 1;
        for (double m : must) g = std::min(g, std::fabs(m - x));
        return g;
      };
      return gap(a) < gap(b);
    });
    fill.erase(worst);
  }
  std::vector<double> ts = must;
  ts.insert(ts.end(), fill.begin(), fill.end());
  std::sort(ts.begin(), ts.end());

  TransferTable table;
  table.t = ts;
  table.absorption.clear(), table.emission.clear();
  for (double t : ts) {
    const double o = opacity_at(opacity, t);
    const Rgb c = colors.empty() ? colormap_linear(colormap, t) : color_at(colors, t);
    table.absorption.push_back(o);
    table.emission.push_back({o * c[0], o * c[1], o * c[2]});
  }
  return table;
}

}  // namespace flowscene

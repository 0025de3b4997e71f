#include "exporters/svg_plot.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <sstream>

namespace flowscene {

namespace {
// Colour-blind-safe palette (Okabe & Ito, 2008).
const char* palette[] = {"#0072B2", "#D55E00", "#009E73", "#CC79A7", "#E69F00", "#56B4E9", "#000000"};

std::string escape(const std::string& s) {
  std::string out;
  for (char c : s) {
    if (c == '<') out += "&lt;";
    else if (c == '>') out += "&gt;";
    else if (c == '&') out += "&amp;";
    else out += c;
  }
  return out;
}
}  // namespace

std::string loglog_svg(const std::string& title, const std::vector<PlotPanel>& panels, const std::string& x_label,
                       const std::string& y_label, int columns) {
  const int pw = 460, ph = 340, ml = 70, mr = 20, mt = 40, mb = 50, top = 40;
  columns = std::max(1, columns);
  const int rows = int((panels.size() + columns - 1) / columns);
  const int width = columns * pw, height = top + rows * ph;
  std::ostringstream s;
  s << "<svg xmlns=\"http://www.w3.org/2000/svg\" width=\"" << width << "\" height=\"" << height
    << "\" font-family=\"sans-serif\" font-size=\"12\">\n<rect width=\"100%\" height=\"100%\" fill=\"white\"/>\n"
    << "<text x=\"" << width / 2 << "\" y=\"24\" text-anchor=\"middle\" font-size=\"16\">" << escape(title)
    << "</text>\n";
  char buf[256];
  for (std::size_t p = 0; p < panels.size(); ++p) {
    const PlotPanel& panel = panels[p];
    const int ox = int(p % columns) * pw, oy = top + int(p / columns) * ph;
    double x0 = 1e300, x1 = -1e300, y0 = 1e300, y1 = -1e300;
    for (const auto& series : panel.series)
      for (auto [x, y] : series.points)
        if (x > 0 && y > 0 && std::isfinite(x) && std::isfinite(y)) {
          x0 = std::min(x0, std::log10(x)), x1 = std::max(x1, std::log10(x));
          y0 = std::min(y0, std::log10(y)), y1 = std::max(y1, std::log10(y));
        }
    if (x0 > x1) x0 = 0, x1 = 1, y0 = 0, y1 = 1;
    x0 = std::floor(x0), x1 = std::max(std::ceil(x1), x0 + 1);
    y0 = std::floor(y0), y1 = std::max(std::ceil(y1), y0 + 1);
    const double left = ox + ml, right = ox + pw - mr, upper = oy + mt, lower = oy + ph - mb;
    auto X = [&](double x) { return left + (std::log10(x) - x0) / (x1 - x0) * (right - left); };
    auto Y = [&](double y) { return lower - (std::log10(y) - y0) / (y1 - y0) * (lower - upper); };
    s << "<text x=\"" << (left + right) / 2 << "\" y=\"" << oy + 22 << "\" text-anchor=\"middle\" font-size=\"14\">"
      << escape(panel.title) << "</text>\n";
    // Decade grid and labels.
    for (double e = x0; e <= x1 + 1e-9; e += 1) {
      double x = left + (e - x0) / (x1 - x0) * (right - left);
      std::snprintf(buf, sizeof buf, "<line x1=\"%.1f\" y1=\"%.1f\" x2=\"%.1f\" y2=\"%.1f\" stroke=\"#ddd\"/>\n", x,
                    upper, x, lower);
      s << buf;
      std::snprintf(buf, sizeof buf, "<text x=\"%.1f\" y=\"%.1f\" text-anchor=\"middle\">1e%d</text>\n", x, lower + 16,
                    int(e));
      s << buf;
    }
    for (double e = y0; e <= y1 + 1e-9; e += 1) {
      double y = lower - (e - y0) / (y1 - y0) * (lower - upper);
      std::snprintf(buf, sizeof buf, "<line x1=\"%.1f\" y1=\"%.1f\" x2=\"%.1f\" y2=\"%.1f\" stroke=\"#ddd\"/>\n", left,
                    y, right, y);
      s << buf;
      std::snprintf(buf, sizeof buf, "<text x=\"%.1f\" y=\"%.1f\" text-anchor=\"end\">1e%d</text>\n", left - 6, y + 4,
                    int(e));
      s << buf;
    }
    std::snprintf(buf, sizeof buf,
                  "<rect x=\"%.1f\" y=\"%.1f\" width=\"%.1f\" height=\"%.1f\" fill=\"none\" stroke=\"#444\"/>\n", left,
                  upper, right - left, lower - upper);
    s << buf;
    s << "<text x=\"" << (left + right) / 2 << "\" y=\"" << lower + 36 << "\" text-anchor=\"middle\">"
      << escape(x_label) << "</text>\n";
    s << "<text transform=\"translate(" << ox + 16 << "," << (upper + lower) / 2
      << ") rotate(-90)\" text-anchor=\"middle\">" << escape(y_label) << "</text>\n";
    for (std::size_t k = 0; k < panel.series.size(); ++k) {
      const PlotSeries& series = panel.series[k];
      const char* color = palette[k % (sizeof palette / sizeof *palette)];
      std::string path;
      for (auto [x, y] : series.points) {
        if (!(x > 0 && y > 0 && std::isfinite(x) && std::isfinite(y))) continue;
        std::snprintf(buf, sizeof buf, "%s%.1f,%.1f", path.empty() ? "M" : " L", X(x), Y(y));
        path += buf;
        std::snprintf(buf, sizeof buf, "<circle cx=\"%.1f\" cy=\"%.1f\" r=\"3\" fill=\"%s\"/>\n", X(x), Y(y), color);
        s << buf;
      }
      if (!path.empty()) s << "<path d=\"" << path << "\" fill=\"none\" stroke=\"" << color << "\" stroke-width=\"1.5\"/>\n";
      std::snprintf(buf, sizeof buf,
                    "<rect x=\"%.1f\" y=\"%.1f\" width=\"12\" height=\"3\" fill=\"%s\"/><text x=\"%.1f\" y=\"%.1f\">",
                    right - 110, upper + 12 + 16.0 * k, color, right - 94, upper + 17 + 16.0 * k);
      s << buf << escape(series.label) << "</text>\n";
    }
  }
  s << "</svg>\n";
  return s.str();
}

std::string histogram_svg(const std::string& title, double lo, double hi, const std::vector<long long>& counts,
                          const std::string& x_label) {
  const int width = 640, height = 400, ml = 70, mr = 20, mt = 40, mb = 50;
  const double pw = width - ml - mr, ph = height - mt - mb;
  long long peak = 1;
  for (long long c : counts) peak = std::max(peak, c);
  const double decades = std::max(1.0, std::ceil(std::log10(double(peak))));
  auto y_of = [&](double count) { return mt + ph - ph * std::log10(std::max(count, 1.0)) / decades; };
  std::ostringstream s;
  char buf[256];
  s << "<svg xmlns=\"http://www.w3.org/2000/svg\" width=\"" << width << "\" height=\"" << height
    << "\" font-family=\"sans-serif\" font-size=\"12\">\n<rect width=\"100%\" height=\"100%\" fill=\"white\"/>\n"
    << "<text x=\"" << width / 2 << "\" y=\"24\" text-anchor=\"middle\" font-size=\"16\">" << escape(title)
    << "</text>\n";
  for (int d = 0; d <= int(decades); ++d) {
    const double y = y_of(std::pow(10.0, d));
    std::snprintf(buf, sizeof buf,
                  "<line x1=\"%d\" y1=\"%.1f\" x2=\"%d\" y2=\"%.1f\" stroke=\"#ddd\"/><text x=\"%d\" y=\"%.1f\" "
                  "text-anchor=\"end\">1e%d</text>\n",
                  ml, y, width - mr, y, ml - 6, y + 4, d);
    s << buf;
  }
  const double bw = pw / std::max<std::size_t>(counts.size(), 1);
  for (std::size_t b = 0; b < counts.size(); ++b) {
    if (counts[b] <= 0) continue;
    const double y = y_of(double(counts[b]));
    std::snprintf(buf, sizeof buf, "<rect x=\"%.2f\" y=\"%.2f\" width=\"%.2f\" height=\"%.2f\" fill=\"%s\"/>\n",
                  ml + b * bw, y, std::max(bw - 1, 0.5), mt + ph - y, palette[0]);
    s << buf;
  }
  for (int t = 0; t <= 4; ++t) {
    const double x = ml + pw * t / 4, v = lo + (hi - lo) * t / 4;
    std::snprintf(buf, sizeof buf, "<text x=\"%.1f\" y=\"%.1f\" text-anchor=\"middle\">%.4g</text>\n", x,
                  mt + ph + 18, v);
    s << buf;
  }
  std::snprintf(buf, sizeof buf,
                "<rect x=\"%d\" y=\"%d\" width=\"%.0f\" height=\"%.0f\" fill=\"none\" stroke=\"black\"/>\n", ml,
                mt, pw, ph);
  s << buf;
  s << "<text x=\"" << ml + pw / 2 << "\" y=\"" << height - 10 << "\" text-anchor=\"middle\">" << escape(x_label)
    << "</text>\n<text x=\"16\" y=\"" << mt + ph / 2 << "\" text-anchor=\"middle\" transform=\"rotate(-90 16 "
    << mt + ph / 2 << ")\">voxels (log scale)</text>\n</svg>\n";
  return s.str();
}

}  // namespace flowscene

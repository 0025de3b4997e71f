#include "render/color_bar.h"

#include "util/errors.h"

#include <OpenImageIO/imagebuf.h>
#include <OpenImageIO/imagebufalgo.h>

#include <algorithm>
#include <cmath>
#include <cstdio>

namespace flowscene {

std::vector<double> nice_ticks(double lo, double hi) {
  std::vector<double> ticks;
  if (!(hi > lo) || !std::isfinite(lo) || !std::isfinite(hi)) return {lo};
  // About five ticks: the 1-2-5 step nearest (in ratio) to a fifth of the range.
  const double raw = (hi - lo) / 5;
  const double power = std::pow(10.0, std::floor(std::log10(raw)));
  double step = power, best = 1e300;
  for (double m : {1.0, 2.0, 5.0, 10.0})
    if (double miss = std::abs(std::log(m * power / raw)); miss < best) best = miss, step = m * power;
  for (long long k = (long long)std::ceil(lo / step - 1e-9); double(k) * step <= hi + 1e-9 * step; ++k)
    ticks.push_back(double(k) * step);
  return ticks;
}

namespace {
std::string label(double v) {
  char buf[32];
  std::snprintf(buf, sizeof buf, "%.4g", std::abs(v) < 1e-12 ? 0.0 : v);
  return buf;
}

}  // namespace

int color_bar_exponent(double lo, double hi) {
  const double a = std::max(std::abs(lo), std::abs(hi));
  if (!(a > 0) || (a >= 1e-2 && a < 1e4)) return 0;
  return int(std::floor(std::log10(a)));
}

Image make_color_bar(const ColorBarSpec& spec, int width, int height) {
  OIIO::ImageBuf buf(OIIO::ImageSpec(width, height, 4, OIIO::TypeDesc::FLOAT));
  OIIO::ImageBufAlgo::zero(buf);
  const int exponent = color_bar_exponent(spec.lo, spec.hi);
  const double unit = std::pow(10.0, exponent);
  const int bar_x0 = 2, bar_x1 = std::max(bar_x0 + 3, width / 4);
  const float ink[4] = {float(spec.text_color[0]), float(spec.text_color[1]), float(spec.text_color[2]), 1.0f};
  auto text = [&](int x, int y, const std::string& s, int size) {
    if (s.empty()) return;
    if (!OIIO::ImageBufAlgo::render_text(buf, x, y, s, size, "DejaVuSans", ink))
      throw RunError("colour bar: cannot draw text with the font DejaVu Sans (Debian package fonts-dejavu-core): " +
                     buf.geterror());
  };
  const auto text_width = [&](const std::string& s, int size) {
    const OIIO::ROI r = OIIO::ImageBufAlgo::text_size(s, size, "DejaVuSans");
    return r.defined() ? r.width() : 0;
  };
  // Ticks: at the band edges when banded (every one if few, else the round values).
  std::vector<double> ticks = spec.band_colors.empty() || spec.levels.size() > 6 ? nice_ticks(spec.lo, spec.hi)
                                                                                 : spec.levels;
  if (!spec.band_colors.empty() && spec.levels.size() <= 6) {
    ticks.insert(ticks.begin(), spec.lo);
    ticks.push_back(spec.hi);
  }
  // The fonts shrink (to 7 px at least) until the widest label fits beside the bar
  // and the title above it; a power of ten that does not fit after the title goes
  // on a line of its own.
  const int full = std::clamp(height / 16, 7, 28);
  int font = full;
  for (; font > 7; --font) {
    int widest = 0;
    for (double t : ticks) widest = std::max(widest, text_width(label(t / unit), font));
    if (bar_x1 + 3 + std::max(2, font / 3) + widest <= width) break;
  }
  std::vector<std::string> title;
  if (!spec.title.empty()) title.push_back(spec.title);
  if (exponent != 0) {
    const std::string power = "(x10^" + std::to_string(exponent) + ")";
    if (!title.empty() && bar_x0 + text_width(title[0] + " " + power, full) <= width) title[0] += " " + power;
    else title.push_back(power);
  }
  int title_font = full;
  for (const auto& line : title)
    while (title_font > 7 && bar_x0 + text_width(line, title_font) > width) --title_font;
  const int top = int(title.size()) * (title_font + 2) + font / 2 + 2, bottom = height - font / 2 - 2;  // the bar's rows
  const double span = spec.hi - spec.lo;
  auto row_of = [&](double v) { return bottom - (v - spec.lo) / span * (bottom - top); };
  auto color_at_row = [&](int y) -> Rgb {
    const double v = spec.lo + (bottom - (y + 0.5)) / double(bottom - top) * span;
    if (spec.band_colors.empty()) return spec.color_of(v);
    const auto band = std::size_t(std::upper_bound(spec.levels.begin(), spec.levels.end(), v) - spec.levels.begin());
    return spec.band_colors[std::min(band, spec.band_colors.size() - 1)];
  };
  for (int y = top; y < bottom; ++y) {
    const Rgb c = color_at_row(y);
    const float px[4] = {float(c[0]), float(c[1]), float(c[2]), 1.0f};
    for (int x = bar_x0; x < bar_x1; ++x) buf.setpixel(x, y, px);
  }
  for (double t : ticks) {
    if (t < spec.lo - 1e-9 * std::abs(span) || t > spec.hi + 1e-9 * std::abs(span)) continue;
    const int y = std::clamp(int(std::lround(row_of(t))), top, bottom - 1);
    for (int x = bar_x1; x < std::min(width, bar_x1 + 3); ++x) buf.setpixel(x, y, ink);
    text(bar_x1 + 3 + std::max(2, font / 3), y + font / 3, label(t / unit), font);
  }
  for (std::size_t l = 0; l < title.size(); ++l) text(bar_x0, int(l + 1) * (title_font + 2) - 1, title[l], title_font);
  Image out(width, height);
  buf.get_pixels(OIIO::ROI(0, width, 0, height, 0, 1, 0, 4), OIIO::TypeDesc::FLOAT, out.rgba.data());
  // Text is blended over transparent black, which leaves premultiplied colour
  // where its edges are soft; the overlay is straight alpha.
  for (std::size_t i = 0; i < out.rgba.size(); i += 4) {
    const float a = out.rgba[i + 3];
    if (a > 0 && a < 1)
      for (int k = 0; k < 3; ++k) out.rgba[i + std::size_t(k)] = std::min(1.0f, out.rgba[i + std::size_t(k)] / a);
  }
  return out;
}

}  // namespace flowscene

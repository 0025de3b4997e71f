#include "render/color_bar.h"

#include "util/errors.h"

#include <ft2build.h>
#include FT_FREETYPE_H

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <sstream>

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
  // A range near the smallest doubles: its fifth rounds to 0, and no step counts it.
  if (!(step > 0) || !((hi - lo) / step < 100)) return {lo, hi};
  for (long long k = (long long)std::ceil(lo / step - 1e-9); double(k) * step <= hi + 1e-9 * step; ++k)
    ticks.push_back(double(k) * step);
  return ticks;
}

namespace {

// The first file named `name` under a fonts folder of the XDG base directories
// ($XDG_DATA_HOME, then $XDG_DATA_DIRS, with the specification's defaults).
std::filesystem::path find_font(const std::string& name) {
  std::vector<std::filesystem::path> roots;
  const char* home = std::getenv("HOME");
  const char* data_home = std::getenv("XDG_DATA_HOME");
  if (data_home && *data_home) roots.emplace_back(data_home);
  else if (home && *home) roots.push_back(std::filesystem::path(home) / ".local/share");
  const char* dirs = std::getenv("XDG_DATA_DIRS");
  std::stringstream list(dirs && *dirs ? dirs : "/usr/local/share:/usr/share");
  for (std::string dir; std::getline(list, dir, ':');)
    if (!dir.empty()) roots.emplace_back(dir);
  std::error_code ec;
  for (const auto& root : roots) {
    const auto fonts = root / "fonts";
    if (!std::filesystem::is_directory(fonts, ec)) continue;
    for (auto it = std::filesystem::recursive_directory_iterator(
             fonts, std::filesystem::directory_options::skip_permission_denied, ec);
         !ec && it != std::filesystem::recursive_directory_iterator(); it.increment(ec))
      if (it->path().filename() == name) return it->path();
  }
  return {};
}

// UTF-8 to code points (a malformed byte stands for itself).
std::vector<std::uint32_t> code_points(const std::string& s) {
  std::vector<std::uint32_t> out;
  for (std::size_t i = 0; i < s.size();) {
    const auto b = static_cast<unsigned char>(s[i]);
    const int n = b >= 0xf0 ? 3 : b >= 0xe0 ? 2 : b >= 0xc0 ? 1 : 0;
    std::uint32_t c = n == 0 ? b : b & (0x3f >> n);
    bool ok = i + std::size_t(n) < s.size() + (n == 0);
    for (int k = 1; ok && k <= n; ++k) {
      const auto t = static_cast<unsigned char>(s[i + std::size_t(k)]);
      ok = (t & 0xc0) == 0x80;
      c = (c << 6) | (t & 0x3f);
    }
    out.push_back(ok ? c : b);
    i += ok ? std::size_t(n) + 1 : 1;
  }
  return out;
}

// Labels in DejaVu Sans, rasterized by FreeType. draw() blends each glyph's
// coverage a as ink * a + old * (1 - a) on every channel, alpha too (premultiplied
// over transparent black); (x, y) is the left end of the baseline.
class LabelFont {
 public:
  LabelFont() {
    const std::filesystem::path file = find_font("DejaVuSans.ttf");
    if (FT_Init_FreeType(&library_)) throw RunError("colour bar: cannot start FreeType");
    if (file.empty() || FT_New_Face(library_, file.c_str(), 0, &face_)) {
      FT_Done_FreeType(library_);
      throw RunError("colour bar: cannot find the font DejaVu Sans (DejaVuSans.ttf, Debian package fonts-dejavu-core)");
    }
  }
  ~LabelFont() {
    FT_Done_Face(face_);
    FT_Done_FreeType(library_);
  }
  LabelFont(const LabelFont&) = delete;
  LabelFont& operator=(const LabelFont&) = delete;

  // The pen's advance over s at `size` pixels, in pixels.
  int width(const std::string& s, int size) {
    FT_Set_Pixel_Sizes(face_, 0, FT_UInt(size));
    long advance = 0;
    for (std::uint32_t c : code_points(s))
      if (!FT_Load_Char(face_, c, FT_LOAD_DEFAULT)) advance += face_->glyph->advance.x;
    return int(advance >> 6);
  }

  void draw(Image& image, int x, int y, const std::string& s, int size, const float ink[4]) {
    FT_Set_Pixel_Sizes(face_, 0, FT_UInt(size));
    long pen = long(x) << 6;
    for (std::uint32_t c : code_points(s)) {
      if (FT_Load_Char(face_, c, FT_LOAD_RENDER)) continue;
      const FT_GlyphSlot g = face_->glyph;
      const FT_Bitmap& bm = g->bitmap;
      const int left = int(pen >> 6) + g->bitmap_left, top = y - g->bitmap_top;
      for (int r = 0; r < int(bm.rows); ++r)
        for (int col = 0; col < int(bm.width); ++col) {
          const int px = left + col, py = top + r;
          if (px < 0 || py < 0 || px >= image.width || py >= image.height) continue;
          const float a = bm.buffer[r * bm.pitch + col] / 255.0f;
          float* d = image.pixel(px, py);
          for (int k = 0; k < 4; ++k) d[k] = ink[k] * a + d[k] * (1 - a);
        }
      pen += g->advance.x;
    }
  }

 private:
  FT_Library library_ = nullptr;
  FT_Face face_ = nullptr;
};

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
  Image out(width, height);  // transparent black
  LabelFont typeface;
  const int exponent = color_bar_exponent(spec.lo, spec.hi);
  const double unit = std::pow(10.0, exponent);
  const int bar_x0 = 2, bar_x1 = std::max(bar_x0 + 3, width / 4);
  const float ink[4] = {float(spec.text_color[0]), float(spec.text_color[1]), float(spec.text_color[2]), 1.0f};
  auto text = [&](int x, int y, const std::string& s, int size) {
    if (!s.empty()) typeface.draw(out, x, y, s, size, ink);
  };
  const auto text_width = [&](const std::string& s, int size) { return typeface.width(s, size); };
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
    for (int x = bar_x0; x < bar_x1; ++x) std::copy(px, px + 4, out.pixel(x, y));
  }
  for (double t : ticks) {
    if (t < spec.lo - 1e-9 * std::abs(span) || t > spec.hi + 1e-9 * std::abs(span)) continue;
    const int y = std::clamp(int(std::lround(row_of(t))), top, bottom - 1);
    for (int x = bar_x1; x < std::min(width, bar_x1 + 3); ++x) std::copy(ink, ink + 4, out.pixel(x, y));
    text(bar_x1 + 3 + std::max(2, font / 3), y + font / 3, label(t / unit), font);
  }
  for (std::size_t l = 0; l < title.size(); ++l) text(bar_x0, int(l + 1) * (title_font + 2) - 1, title[l], title_font);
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

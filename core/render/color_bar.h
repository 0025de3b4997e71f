// Colour bars: a vertical bar of the colours a look uses, ticks with labels and a
// title, drawn into an RGBA image that every renderer lays over its picture
// (manifest "overlays"), so the figure explains itself.
#pragma once

#include "render/image.h"
#include "scene/manifest.h"

#include <functional>
#include <string>
#include <vector>

namespace flowscene {

struct ColorBarSpec {
  std::string title;
  double lo = 0, hi = 1;         // the values at the bar's bottom and top
  std::vector<double> levels;    // banded: the interior contour levels (each gets a tick)
  std::vector<Rgb> band_colors;  // banded: levels.size() + 1 colours, bottom up; empty: smooth
  std::function<Rgb(double)> color_of;  // smooth: colour of a value
  Rgb text_color{1, 1, 1};
};

// The bar as a width x height RGBA image (linear RGB, straight alpha; transparent
// around the bar and the text). Labels use DejaVu Sans through FreeType.
Image make_color_bar(const ColorBarSpec& spec, int width, int height);

// The power of ten a bar over [lo, hi] factors out of its labels (0 for ranges
// whose largest magnitude lies in [0.01, 10^4)): the ticks then show mantissas and
// the title ends in "(x10^e)", as plots label large and tiny ranges.
int color_bar_exponent(double lo, double hi);

// Tick values for [lo, hi]: multiples of a 1-2-5 step near a fifth of the range
// (about five ticks).
std::vector<double> nice_ticks(double lo, double hi);

}  // namespace flowscene

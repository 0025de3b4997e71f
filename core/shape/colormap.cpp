#include "shape/colormap.h"

#include "util/errors.h"

#include <algorithm>
#include <array>
#include <cmath>
#include <vector>

namespace flowscene {

double srgb_to_linear(double c) {
  return c <= 0.04045 ? c / 12.92 : std::pow((c + 0.055) / 1.055, 2.4);
}
double linear_to_srgb(double c) {
  c = std::clamp(c, 0.0, 1.0);
  return c <= 0.0031308 ? 12.92 * c : 1.055 * std::pow(c, 1.0 / 2.4) - 0.055;
}

namespace {
using Table = std::vector<std::array<double, 3>>;

// Nine control points approximating matplotlib's viridis and magma (sRGB).
const Table viridis = {{0.267004, 0.004874, 0.329415}, {0.282623, 0.140926, 0.457517},
                       {0.253935, 0.265254, 0.529983}, {0.206756, 0.371758, 0.553117},
                       {0.163625, 0.471133, 0.558148}, {0.127568, 0.566949, 0.550556},
                       {0.134692, 0.658636, 0.517649}, {0.477504, 0.821444, 0.318195},
                       {0.993248, 0.906157, 0.143936}};
const Table magma = {{0.001462, 0.000466, 0.013866}, {0.078815, 0.054184, 0.211667},
                     {0.232077, 0.059889, 0.437695}, {0.390384, 0.100379, 0.501864},
                     {0.550287, 0.161158, 0.505719}, {0.716387, 0.214982, 0.475290},
                     {0.868793, 0.287728, 0.409303}, {0.973381, 0.461520, 0.361965},
                     {0.987053, 0.991438, 0.749504}};
const Table gray = {{0, 0, 0}, {1, 1, 1}};
// Diverging, for signed fields: Moreland's cool-warm (2009) through its three
// published anchors, blue (59, 76, 192), grey (221, 221, 221), red (180, 4, 38).
const Table coolwarm = {{59 / 255.0, 76 / 255.0, 192 / 255.0}, {221 / 255.0, 221 / 255.0, 221 / 255.0},
                        {180 / 255.0, 4 / 255.0, 38 / 255.0}};
// Seed 002's signed map for helicity (its paper colours): negative cyan, zero
// yellow, positive magenta.
const Table cyan_yellow_magenta = {{0, 1, 1}, {1, 1, 0}, {1, 0, 1}};

// Seed 001's contour table (sec. 3.3 c): pure blue, red rising to full, then blue
// falling to pure red; no green anywhere.
const Table blue_red = {{0, 0, 1}, {1, 0, 1}, {1, 0, 0}};

struct Named {
  const char* name;
  const Table* table;
};
const Named named[] = {{"viridis", &viridis}, {"magma", &magma},       {"gray", &gray},
                       {"coolwarm", &coolwarm}, {"cyan_yellow_magenta", &cyan_yellow_magenta},
                       {"blue_red", &blue_red}};
}  // namespace

const std::vector<std::string>& colormap_names() {
  static const std::vector<std::string> names = [] {
    std::vector<std::string> n;
    for (const auto& m : named) n.push_back(m.name);
    return n;
  }();
  return names;
}

Rgb colormap_linear(const std::string& name, double t) {
  const Table* table = nullptr;
  std::string known;
  for (const auto& m : named) {
    if (name == m.name) table = m.table;
    known += (known.empty() ? "" : ", ") + std::string(m.name);
  }
  if (!table) throw UsageError("unknown colormap '" + name + "' (known: " + known + ")");
  t = std::isfinite(t) ? std::clamp(t, 0.0, 1.0) : 0.0;
  double x = t * double(table->size() - 1);
  std::size_t i = std::min(std::size_t(x), table->size() - 2);
  double f = x - double(i);
  Rgb out;
  for (int c = 0; c < 3; ++c)
    out[c] = srgb_to_linear((*table)[i][c] * (1 - f) + (*table)[i + 1][c] * f);
  return out;
}

}  // namespace flowscene

#include "render/compare.h"

#include "util/errors.h"

#include <algorithm>
#include <cmath>
#include <limits>

namespace flowscene {

ImageMetrics compare_images(const Image& a, const Image& b) {
  if (a.width != b.width || a.height != b.height)
    throw UsageError("images differ in size: " + std::to_string(a.width) + "x" + std::to_string(a.height) + " and " +
                     std::to_string(b.width) + "x" + std::to_string(b.height));
  ImageMetrics m;
  double sum = 0;
  std::size_t differing = 0, pixels = std::size_t(a.width) * a.height;
  for (std::size_t p = 0; p < pixels; ++p) {
    double worst = 0;
    for (int k = 0; k < 3; ++k) {
      double d = double(a.rgba[4 * p + k]) - double(b.rgba[4 * p + k]);
      sum += d * d;
      worst = std::max(worst, std::fabs(d));
    }
    m.max_abs = std::max(m.max_abs, worst);
    if (worst > 2.0 / 255.0) ++differing;
  }
  m.rmse = std::sqrt(sum / double(3 * pixels));
  m.psnr = m.rmse > 0 ? 20.0 * std::log10(1.0 / m.rmse) : std::numeric_limits<double>::infinity();
  m.differing_fraction = double(differing) / double(pixels);
  return m;
}

Image difference_image(const Image& a, const Image& b, double gain) {
  Image d(a.width, a.height);
  for (std::size_t i = 0; i < d.rgba.size(); ++i)
    d.rgba[i] = (i % 4 == 3) ? 1.0f : float(std::clamp(gain * std::fabs(a.rgba[i] - b.rgba[i]), 0.0, 1.0));
  return d;
}

}  // namespace flowscene

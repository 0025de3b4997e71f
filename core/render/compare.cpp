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
  // With transparency (some alpha below 1) the colours are compared premultiplied,
  // where a clear pixel's colour means nothing, and alpha counts as a fourth channel.
  bool with_alpha = false;
  for (std::size_t p = 0; p < pixels && !with_alpha; ++p) with_alpha = a.rgba[4 * p + 3] < 1 || b.rgba[4 * p + 3] < 1;
  const int channels = with_alpha ? 4 : 3;
  for (std::size_t p = 0; p < pixels; ++p) {
    double worst = 0;
    const double wa = with_alpha ? a.rgba[4 * p + 3] : 1.0, wb = with_alpha ? b.rgba[4 * p + 3] : 1.0;
    for (int k = 0; k < channels; ++k) {
      const double va = k < 3 ? wa * a.rgba[4 * p + k] : wa, vb = k < 3 ? wb * b.rgba[4 * p + k] : wb;
      const double d = va - vb;
      sum += d * d;
      worst = std::max(worst, std::fabs(d));
    }
    m.max_abs = std::max(m.max_abs, worst);
    if (worst > 2.0 / 255.0) ++differing;
  }
  m.rmse = std::sqrt(sum / double(channels * pixels));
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

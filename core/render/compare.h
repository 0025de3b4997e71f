// Image comparison: the metrics `flowscene compare` prints and the render tests
// assert on. Images are compared as stored (PNG values are sRGB-encoded, in [0,1]),
// over the R, G and B channels; when either image has transparent pixels, over the
// colours premultiplied by alpha and alpha itself.
#pragma once

#include "render/image.h"

#include <string>

namespace flowscene {

struct ImageMetrics {
  double rmse = 0;     // root mean square difference over RGB, values in [0,1]
  double psnr = 0;     // 20 log10(1 / rmse) in dB; infinite for identical images
  double max_abs = 0;  // largest absolute channel difference
  double differing_fraction = 0;  // pixels whose largest channel difference exceeds 2/255
};

// Throws UsageError when the sizes differ.
ImageMetrics compare_images(const Image& a, const Image& b);

// |a - b| per channel, scaled by `gain` and clamped, for looking at where they differ.
Image difference_image(const Image& a, const Image& b, double gain = 4.0);

}  // namespace flowscene

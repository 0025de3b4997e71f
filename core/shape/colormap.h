// Named colormaps, as piecewise-linear tables evaluated in linear RGB.
//
// Tables hold sRGB-encoded control points (as published with matplotlib); they are
// decoded to linear RGB before interpolation is applied by callers that render,
// so every renderer receives the same linear colours.
#pragma once

#include "scene/manifest.h"

#include <string>
#include <vector>

namespace flowscene {

// Colour of the named map at t in [0,1] (clamped), linear RGB. Names: viridis,
// magma, gray, seed 001's blue_red (blue, magenta, red: no green), and for signed
// fields coolwarm and cyan_yellow_magenta. Throws
// UsageError for an unknown name.
Rgb colormap_linear(const std::string& name, double t);
const std::vector<std::string>& colormap_names();

double srgb_to_linear(double c);
double linear_to_srgb(double c);

}  // namespace flowscene

// Transfer functions for scalar volumes: a colormap and piecewise-linear opacity
// points turned into the table every renderer evaluates the same way
// (TransferTable in scene/manifest.h).
#pragma once

#include "scene/manifest.h"

#include <array>
#include <string>
#include <vector>

namespace flowscene {

// Maps whose middle is "zero" (coolwarm, cyan_yellow_magenta): their default
// opacity is |2t - 1| and their default range is symmetric about 0.
bool is_diverging_colormap(const std::string& name);

// The default opacity points (t, o) for a colormap.
std::vector<std::array<double, 2>> default_opacity(const std::string& colormap);

// Opacity through the points (t, o), constant beyond the first and last.
double opacity_at(const std::vector<std::array<double, 2>>& points, double t);

// Colour points (t, r, g, b), linear RGB: a colormap of the user's own.
using ColorPoints = std::vector<std::array<double, 4>>;
// Colour through the points at t, constant beyond the first and last.
Rgb color_at(const ColorPoints& points, double t);

// The table: entries at every opacity and colour point and at evenly spaced t
// between them (32 in all at most), holding A = O(t) and E = O(t) * C(t). C is
// the named colormap, or piecewise linear through `colors` when given.
TransferTable make_transfer_table(const std::string& colormap, const std::vector<std::array<double, 2>>& opacity,
                                  const ColorPoints& colors = {});

}  // namespace flowscene

// RGBA float images in linear colour, and their PNG (libpng) and EXR (OpenEXR) files.
#pragma once

#include <filesystem>
#include <vector>

namespace flowscene {

struct Image {
  int width = 0, height = 0;
  std::vector<float> rgba;  // 4 floats per pixel, rows from the top, linear RGB, straight alpha

  Image() = default;
  Image(int w, int h) : width(w), height(h), rgba(std::size_t(w) * h * 4, 0.0f) {}
  float* pixel(int x, int y) { return &rgba[4 * (std::size_t(y) * width + x)]; }
  const float* pixel(int x, int y) const { return &rgba[4 * (std::size_t(y) * width + x)]; }
};

// Writes .png (8-bit sRGB-encoded RGBA) or .exr (half, linear RGBA) by extension.
void write_image(const std::filesystem::path& path, const Image& image);

// Writes raw data (not colours) as a 32-bit float OpenEXR file of `channels`
// (3 or 4) channels, rows from the top: lookup tables that renderers sample by
// texel. Throws RunError.
void write_float_exr(const std::filesystem::path& path, int width, int height, int channels,
                     const std::vector<float>& values);

// Inverts a written PNG's colours in place, as stored (1 - the sRGB value; alpha
// kept): seed 002's figures for paper. Throws InputError or RunError.
void invert_png_for_print(const std::filesystem::path& path);

// An image read from a PNG (sRGB-encoded colour, straight alpha) to linear RGB,
// alpha kept.
void decode_srgb(Image& image);

// Reads a .png (any colour type, 8 or 16 bits) or .exr (R, G, B or Y, and A) as
// float RGBA in the file's own encoding (no colour conversion: PNGs stay
// sRGB-encoded). Throws InputError, also for other formats.
Image read_image(const std::filesystem::path& path);

}  // namespace flowscene

#include "render/image.h"

#include "util/write_file.h"
#include "shape/colormap.h"
#include "util/errors.h"

#include <OpenImageIO/imageio.h>

#include <algorithm>
#include <cmath>

namespace flowscene {

void write_image(const std::filesystem::path& path, const Image& image) {
  const std::string ext = path.extension().string();
  write_via_temp(path, [&](const std::filesystem::path& tmp) {
    // OpenImageIO picks the format from the name, so keep the real extension last.
    std::filesystem::path named = tmp;
    named += ext;
    auto out = OIIO::ImageOutput::create(named.string());
    if (!out) throw RunError(path.string() + ": no image writer for '" + ext + "'");
    if (ext == ".exr") {
      OIIO::ImageSpec spec(image.width, image.height, 4, OIIO::TypeDesc::HALF);
      if (!out->open(named.string(), spec) || !out->write_image(OIIO::TypeDesc::FLOAT, image.rgba.data()))
        throw RunError(path.string() + ": " + out->geterror());
    } else {
      std::vector<unsigned char> bytes(image.rgba.size());
      for (std::size_t i = 0; i < image.rgba.size(); ++i) {
        double v = (i % 4 == 3) ? std::clamp(double(image.rgba[i]), 0.0, 1.0) : linear_to_srgb(image.rgba[i]);
        bytes[i] = static_cast<unsigned char>(std::lround(v * 255.0));
      }
      OIIO::ImageSpec spec(image.width, image.height, 4, OIIO::TypeDesc::UINT8);
      spec.attribute("oiio:ColorSpace", "sRGB");
      // Our alpha is straight, as PNG's is: OpenImageIO would otherwise take the
      // pixels as premultiplied and divide them by alpha on the way out.
      spec.attribute("oiio:UnassociatedAlpha", 1);
      if (!out->open(named.string(), spec) || !out->write_image(OIIO::TypeDesc::UINT8, bytes.data()))
        throw RunError(path.string() + ": " + out->geterror());
    }
    out->close();
    std::filesystem::rename(named, tmp);
  });
}

void write_float_exr(const std::filesystem::path& path, int width, int height, int channels,
                     const std::vector<float>& values) {
  if (values.size() != std::size_t(width) * height * channels) throw RunError(path.string() + ": wrong data size");
  write_via_temp(path, [&](const std::filesystem::path& tmp) {
    std::filesystem::path named = tmp;
    named += ".exr";
    auto out = OIIO::ImageOutput::create(named.string());
    if (!out) throw RunError(path.string() + ": no EXR writer");
    OIIO::ImageSpec spec(width, height, channels, OIIO::TypeDesc::FLOAT);
    spec.attribute("compression", "zip");
    spec.attribute("oiio:UnassociatedAlpha", 1);  // data, not premultiplied colour
    spec.attribute("DateTime", "1970:01:01 00:00:00");  // the same bytes for the same data
    if (!out->open(named.string(), spec) || !out->write_image(OIIO::TypeDesc::FLOAT, values.data()))
      throw RunError(path.string() + ": " + out->geterror());
    out->close();
    std::filesystem::rename(named, tmp);
  });
}

void decode_srgb(Image& image) {
  for (std::size_t i = 0; i < image.rgba.size(); i += 4)
    for (std::size_t k = 0; k < 3; ++k) image.rgba[i + k] = float(srgb_to_linear(image.rgba[i + k]));
}

void invert_png_for_print(const std::filesystem::path& path) {
  Image stored = read_image(path);  // sRGB values as stored
  for (std::size_t i = 0; i < stored.rgba.size(); ++i)
    if (i % 4 != 3) stored.rgba[i] = float(srgb_to_linear(1.0 - std::clamp(double(stored.rgba[i]), 0.0, 1.0)));
  write_image(path, stored);  // encodes back to sRGB: 1 - the old value
}

Image read_image(const std::filesystem::path& path) {
  // Straight alpha as stored (PNG): no premultiplication on the way in.
  OIIO::ImageSpec config;
  config.attribute("oiio:UnassociatedAlpha", 1);
  auto in = OIIO::ImageInput::open(path.string(), &config);
  if (!in) throw InputError(path.string(), "", "cannot read image: " + OIIO::geterror());
  const OIIO::ImageSpec& spec = in->spec();
  if (spec.width < 1 || spec.height < 1 || spec.width > 65536 || spec.height > 65536)
    throw InputError(path.string(), "", "unsupported image size");
  Image image(spec.width, spec.height);
  std::vector<float> raw(std::size_t(spec.width) * spec.height * spec.nchannels);
  if (!in->read_image(0, 0, 0, spec.nchannels, OIIO::TypeDesc::FLOAT, raw.data()))
    throw InputError(path.string(), "", "cannot decode image: " + in->geterror());
  for (std::size_t p = 0; p < std::size_t(spec.width) * spec.height; ++p) {
    const float* src = &raw[p * spec.nchannels];
    float* dst = &image.rgba[4 * p];
    if (spec.nchannels >= 3) {
      dst[0] = src[0], dst[1] = src[1], dst[2] = src[2];
    } else {
      dst[0] = dst[1] = dst[2] = src[0];
    }
    dst[3] = spec.nchannels == 4 ? src[3] : (spec.nchannels == 2 ? src[1] : 1.0f);
  }
  return image;
}

}  // namespace flowscene

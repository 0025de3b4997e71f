// PNG (libpng) and OpenEXR image files: round trips, PNG layouts written here byte
// by byte (not by the library under test), and refusals that name the file.
#include "io/reader_support.h"
#include "render/image.h"
#include "shape/colormap.h"
#include "util/errors.h"

#include <gtest/gtest.h>
#include <zlib.h>

#include <cmath>
#include <cstdint>
#include <filesystem>
#include <fstream>
#include <initializer_list>
#include <random>
#include <string>

namespace flowscene {
namespace {

std::filesystem::path temp_file(const std::string& name) {
  const auto dir = std::filesystem::temp_directory_path() / "flowscene_image_io";
  std::filesystem::create_directories(dir);
  return dir / name;
}

void put_u32(std::string& s, std::uint32_t v) {
  for (int shift = 24; shift >= 0; shift -= 8) s.push_back(char((v >> shift) & 0xff));
}

// One PNG chunk: length, type, data, CRC-32 of type and data (PNG spec, sec. 5.3).
std::string chunk(const std::string& type, const std::string& data) {
  std::string out;
  put_u32(out, std::uint32_t(data.size()));
  const std::string body = type + data;
  out += body;
  put_u32(out, std::uint32_t(crc32(0, reinterpret_cast<const Bytef*>(body.data()), uInt(body.size()))));
  return out;
}

// A PNG of `rows` (each already led by its filter byte 0), with extra chunks
// (PLTE, tRNS) between IHDR and IDAT.
std::string png_bytes(int width, int height, int depth, int color_type, const std::string& rows,
                      const std::string& extra = "") {
  std::string ihdr;
  put_u32(ihdr, std::uint32_t(width));
  put_u32(ihdr, std::uint32_t(height));
  ihdr += {char(depth), char(color_type), 0, 0, 0};
  uLongf size = compressBound(uLong(rows.size()));
  std::string z(size, '\0');
  compress(reinterpret_cast<Bytef*>(z.data()), &size, reinterpret_cast<const Bytef*>(rows.data()), uLong(rows.size()));
  z.resize(size);
  return std::string("\x89PNG\r\n\x1a\n", 8) + chunk("IHDR", ihdr) + extra + chunk("IDAT", z) + chunk("IEND", "");
}

void write_bytes(const std::filesystem::path& path, const std::string& bytes) {
  std::ofstream(path, std::ios::binary) << bytes;
}

TEST(ImageIo, PngRoundTripStoresTheSrgbBytesAndStraightAlpha) {
  Image image(3, 2);
  const float linear[6] = {0.0f, 0.001f, 0.18f, 0.5f, 0.9f, 1.0f};
  for (int p = 0; p < 6; ++p) {
    float* px = image.pixel(p % 3, p / 3);
    px[0] = linear[p], px[1] = linear[5 - p], px[2] = 0.25f;
    px[3] = float(p) / 5;  // straight alpha: the colour is not scaled by it
  }
  const auto path = temp_file("round_trip.png");
  write_image(path, image);
  const Image back = read_image(path);
  ASSERT_EQ(back.width, 3);
  ASSERT_EQ(back.height, 2);
  for (int p = 0; p < 6; ++p)
    for (int k = 0; k < 4; ++k) {
      const double v = image.pixel(p % 3, p / 3)[k];
      const double stored = std::lround((k == 3 ? v : linear_to_srgb(v)) * 255.0) / 255.0;
      EXPECT_NEAR(back.pixel(p % 3, p / 3)[k], stored, 1e-7) << "pixel " << p << " channel " << k;
    }
  Image decoded = back;
  decode_srgb(decoded);  // back to linear within an 8-bit step
  EXPECT_NEAR(decoded.pixel(2, 0)[0], 0.18, 0.18 * 0.02);
}

TEST(ImageIo, ReadsSixteenBitGreyAsStoredWithOpaqueAlpha) {
  const std::uint16_t values[4] = {0, 65535, 32768, 1000};
  std::string rows;
  for (int y = 0; y < 2; ++y) {
    rows.push_back(0);  // filter: none
    for (int x = 0; x < 2; ++x) {
      const std::uint16_t v = values[2 * y + x];
      rows += {char(v >> 8), char(v & 0xff)};  // big-endian samples
    }
  }
  const auto path = temp_file("grey16.png");
  write_bytes(path, png_bytes(2, 2, 16, 0, rows));
  const Image image = read_image(path);
  ASSERT_EQ(image.width, 2);
  for (int p = 0; p < 4; ++p) {
    const float* px = image.pixel(p % 2, p / 2);
    for (int k = 0; k < 3; ++k) EXPECT_NEAR(px[k], values[p] / 65535.0, 1e-7);
    EXPECT_EQ(px[3], 1.0f);
  }
}

TEST(ImageIo, ReadsAPaletteWithTransparencyAsRgba) {
  const std::string palette = {char(255), 0, 0, 0, char(128), char(255)};  // red, azure
  const std::string alpha = {char(255), char(64)};                        // tRNS: entry 1 partly clear
  const std::string rows = {0, 0, 1, 0, 1, 0};                             // 2 x 2, index per pixel
  const auto path = temp_file("palette.png");
  write_bytes(path, png_bytes(2, 2, 8, 3, rows, chunk("PLTE", palette) + chunk("tRNS", alpha)));
  const Image image = read_image(path);
  EXPECT_EQ(image.pixel(0, 0)[0], 1.0f);
  EXPECT_EQ(image.pixel(0, 0)[3], 1.0f);
  EXPECT_NEAR(image.pixel(1, 0)[1], 128 / 255.0, 1e-7);
  EXPECT_NEAR(image.pixel(1, 0)[3], 64 / 255.0, 1e-7);
  EXPECT_NEAR(image.pixel(0, 1)[2], 1.0, 1e-7);
}

TEST(ImageIo, ReadsGreyWithAlpha) {
  const std::string rows = {0, char(200), char(100)};  // 1 x 1: grey 200, alpha 100
  const auto path = temp_file("grey_alpha.png");
  write_bytes(path, png_bytes(1, 1, 8, 4, rows));
  const Image image = read_image(path);
  for (int k = 0; k < 3; ++k) EXPECT_NEAR(image.pixel(0, 0)[k], 200 / 255.0, 1e-7);
  EXPECT_NEAR(image.pixel(0, 0)[3], 100 / 255.0, 1e-7);
}

TEST(ImageIo, FloatExrKeepsEveryBitAndItsRowOrder) {
  std::mt19937 rng(7);
  std::uniform_real_distribution<float> any(-1e6f, 1e6f);
  for (int channels : {3, 4}) {
    const int w = 5, h = 3;
    std::vector<float> values(std::size_t(w * h * channels));
    for (float& v : values) v = any(rng);
    values[0] = 1e-30f;  // tiny and huge magnitudes survive float32 storage
    values[1] = 3e38f;
    const auto path = temp_file("data" + std::to_string(channels) + ".exr");
    write_float_exr(path, w, h, channels, values);
    const Image image = read_image(path);
    ASSERT_EQ(image.width, w);
    ASSERT_EQ(image.height, h);
    for (int y = 0; y < h; ++y)
      for (int x = 0; x < w; ++x)
        for (int k = 0; k < 4; ++k) {
          const float want = k < channels ? values[std::size_t((y * w + x) * channels + k)] : 1.0f;
          EXPECT_EQ(image.pixel(x, y)[k], want) << x << "," << y << " channel " << k;
        }
  }
}

TEST(ImageIo, HalfExrRoundTripIsWithinHalfPrecision) {
  Image image(4, 4);
  for (std::size_t i = 0; i < image.rgba.size(); ++i) image.rgba[i] = float(i) * 0.37f + 0.01f;
  const auto path = temp_file("colour.exr");
  write_image(path, image);
  const Image back = read_image(path);
  for (std::size_t i = 0; i < image.rgba.size(); ++i)
    EXPECT_NEAR(back.rgba[i], image.rgba[i], std::abs(image.rgba[i]) * (1.0 / 1024)) << i;
}

// read_image(path) must throw InputError whose message holds every one of `words`.
void expect_refused(const std::filesystem::path& path, std::initializer_list<std::string> words) {
  try {
    read_image(path);
    ADD_FAILURE() << path << " was read";
  } catch (const InputError& e) {
    for (const std::string& w : words) EXPECT_NE(std::string(e.what()).find(w), std::string::npos) << e.what();
  }
}

TEST(ImageIo, OtherFormatsAndBrokenFilesAreRefusedByName) {
  const auto jpg = temp_file("photo.jpg");
  write_bytes(jpg, "not read");
  expect_refused(jpg, {"photo.jpg", ".png or .exr"});
  EXPECT_THROW(write_image(temp_file("out.tif"), Image(1, 1)), RunError);
  EXPECT_FALSE(std::filesystem::exists(temp_file("out.tif")));

  std::string truncated = png_bytes(8, 8, 8, 6, std::string(8 * (1 + 32), '\0'));
  truncated.resize(truncated.size() / 2);
  const auto broken = temp_file("truncated.png");
  write_bytes(broken, truncated);
  expect_refused(broken, {"truncated.png"});

  // A header claiming 65536 x 65536 16-bit RGBA (about 103 GB with its float
  // copy) is refused before any pixel is allocated.
  if (io::physical_memory_bytes() < 100e9) {
    std::string huge = png_bytes(1, 1, 16, 6, std::string(9, '\0'));
    const std::string ihdr_dims = {0, 1, 0, 0, 0, 1, 0, 0};  // 65536, 65536
    const std::string ihdr_body = ihdr_dims + huge.substr(8 + 8 + 8, 5);
    huge = huge.substr(0, 8) + chunk("IHDR", ihdr_body) + huge.substr(8 + 25);
    const auto big = temp_file("huge.png");
    write_bytes(big, huge);
    expect_refused(big, {"huge.png", "memory"});
  }
  const auto not_exr = temp_file("text.exr");
  write_bytes(not_exr, "plain text, not OpenEXR");
  expect_refused(not_exr, {"text.exr"});
}

}  // namespace
}  // namespace flowscene

#include "render/image.h"

#include "io/reader_support.h"
#include "shape/colormap.h"
#include "util/write_file.h"
#include "util/errors.h"
#include "util/file_extension.h"

#include <ImfChannelList.h>
#include <ImfFrameBuffer.h>
#include <ImfHeader.h>
#include <ImfInputFile.h>
#include <ImfOutputFile.h>
#include <ImfThreading.h>
#include <half.h>
#include <png.h>
#include <tbb/task_arena.h>

#include <algorithm>
#include <cerrno>
#include <cmath>
#include <csetjmp>
#include <cstdio>
#include <cstring>
#include <exception>
#include <memory>
#include <mutex>
#include <string>

// PNG through libpng and OpenEXR through its own library, rather than through
// OpenImageIO: Debian's OpenImageIO pulls in 261 shared libraries (FFmpeg, GDAL,
// OpenCV, GStreamer ...), whose loading took 0.37-0.49 s of every flowscene
// command on the 2-core machine, longer than re-rendering a trace volume's look.

namespace flowscene {

namespace {

constexpr int max_side = 65536;

// libpng reports errors by longjmp to the setjmp in the function that owns its
// structures; those functions hold no C++ object with a destructor of their own.
struct PngMessage {
  char text[256] = "";
};

[[noreturn]] void png_fail(png_structp png, png_const_charp message) {
  auto* m = static_cast<PngMessage*>(png_get_error_ptr(png));
  std::snprintf(m->text, sizeof m->text, "%s", message);
  png_longjmp(png, 1);
}
void png_quiet(png_structp, png_const_charp) {}

// Writes 8-bit RGBA rows (top first) to `file`. Returns false with `message`
// filled on failure.
bool write_png_rows(std::FILE* file, int width, int height, const unsigned char* rgba, PngMessage& message) {
  png_structp png = png_create_write_struct(PNG_LIBPNG_VER_STRING, &message, png_fail, png_quiet);
  if (!png) return std::snprintf(message.text, sizeof message.text, "out of memory"), false;
  png_infop info = png_create_info_struct(png);
  if (!info || setjmp(png_jmpbuf(png))) {
    png_destroy_write_struct(&png, &info);
    return false;
  }
  png_init_io(png, file);
  png_set_IHDR(png, info, png_uint_32(width), png_uint_32(height), 8, PNG_COLOR_TYPE_RGBA, PNG_INTERLACE_NONE,
               PNG_COMPRESSION_TYPE_DEFAULT, PNG_FILTER_TYPE_DEFAULT);
  // The sRGB, gAMA and cHRM chunks: viewers and POV-Ray take the colours as sRGB.
  png_set_sRGB_gAMA_and_cHRM(png, info, PNG_sRGB_INTENT_ABSOLUTE);
  png_write_info(png, info);
  for (int y = 0; y < height; ++y) png_write_row(png, rgba + std::size_t(y) * std::size_t(width) * 4);
  png_write_end(png, info);
  png_destroy_write_struct(&png, &info);
  return true;
}

// Reads a PNG of any colour type and depth as 8- or 16-bit samples of 1 to 4
// channels (palettes and transparency expanded, no colour conversion).
struct PngPixels {
  int width = 0, height = 0, channels = 0, bit_depth = 0;
  std::vector<unsigned char> bytes;  // rows top first; 16-bit samples in host order
};

bool read_png_pixels(std::FILE* file, PngPixels& out, PngMessage& message) {
  png_structp png = png_create_read_struct(PNG_LIBPNG_VER_STRING, &message, png_fail, png_quiet);
  if (!png) return std::snprintf(message.text, sizeof message.text, "out of memory"), false;
  png_infop info = png_create_info_struct(png);
  if (!info || setjmp(png_jmpbuf(png))) {
    png_destroy_read_struct(&png, &info, nullptr);
    return false;
  }
  png_init_io(png, file);
  png_set_user_limits(png, max_side, max_side);
  png_read_info(png, info);
  const int color = png_get_color_type(png, info);
  if (color == PNG_COLOR_TYPE_PALETTE) png_set_palette_to_rgb(png);
  if (color == PNG_COLOR_TYPE_GRAY && png_get_bit_depth(png, info) < 8) png_set_expand_gray_1_2_4_to_8(png);
  if (png_get_valid(png, info, PNG_INFO_tRNS)) png_set_tRNS_to_alpha(png);
  if (png_get_bit_depth(png, info) == 16) png_set_swap(png);  // to host order (little-endian)
  const int passes = png_set_interlace_handling(png);
  png_read_update_info(png, info);
  out.width = int(png_get_image_width(png, info));
  out.height = int(png_get_image_height(png, info));
  out.channels = png_get_channels(png, info);
  out.bit_depth = png_get_bit_depth(png, info);
  const std::size_t row = png_get_rowbytes(png, info);
  // The samples and the float image made from them must fit in memory.
  const double bytes = double(row) * out.height + 16.0 * out.width * out.height;
  if (bytes > io::physical_memory_bytes()) {
    std::snprintf(message.text, sizeof message.text, "%d x %d pixels need %.3g GB, more than this machine's memory",
                  out.width, out.height, bytes / 1e9);
    png_destroy_read_struct(&png, &info, nullptr);
    return false;
  }
  out.bytes.resize(row * std::size_t(out.height));
  for (int pass = 0; pass < passes; ++pass)
    for (int y = 0; y < out.height; ++y) png_read_row(png, out.bytes.data() + row * std::size_t(y), nullptr);
  png_read_end(png, nullptr);
  png_destroy_read_struct(&png, &info, nullptr);
  return true;
}

struct FileCloser {
  void operator()(std::FILE* f) const { std::fclose(f); }
};
using File = std::unique_ptr<std::FILE, FileCloser>;

void write_png(const std::filesystem::path& path, const std::filesystem::path& tmp, const Image& image) {
  std::vector<unsigned char> bytes(image.rgba.size());
  for (std::size_t i = 0; i < image.rgba.size(); ++i) {
    double v = (i % 4 == 3) ? std::clamp(double(image.rgba[i]), 0.0, 1.0) : linear_to_srgb(image.rgba[i]);
    bytes[i] = static_cast<unsigned char>(std::lround(v * 255.0));
  }
  File file(std::fopen(tmp.c_str(), "wb"));
  if (!file) throw RunError(path.string() + ": cannot write: " + std::strerror(errno));
  PngMessage message;
  if (!write_png_rows(file.get(), image.width, image.height, bytes.data(), message))
    throw RunError(path.string() + ": " + message.text);
  if (std::fflush(file.get()) != 0) throw RunError(path.string() + ": cannot write: " + std::strerror(errno));
}

// OpenEXR (de)compresses its 16-row ZIP blocks on the threads of its global pool,
// which starts empty (every block on the calling thread): here one thread per
// core flowscene may use. Blocks are written in order, so the bytes are the same
// for any count. Returns the count, which a file also takes as its number of
// blocks in flight.
int exr_threads() {
  static std::mutex pool;
  const int n = tbb::this_task_arena::max_concurrency() > 1 ? tbb::this_task_arena::max_concurrency() : 0;
  const std::lock_guard<std::mutex> lock(pool);
  if (Imf::globalThreadCount() != n) Imf::setGlobalThreadCount(n);
  return n;
}

// Rows from the top, `channels` floats a pixel, named R, G, B (, A).
void write_exr(const std::filesystem::path& path, const std::filesystem::path& tmp, int width, int height,
               int channels, const float* values, Imf::PixelType type) {
  try {
    Imf::Header header(width, height);
    header.compression() = Imf::ZIP_COMPRESSION;
    static const char* names[] = {"R", "G", "B", "A"};
    const std::size_t count = std::size_t(width) * std::size_t(height) * std::size_t(channels);
    // A file's half channels need half pixels in memory: rounded to nearest here.
    std::vector<half> halves;
    if (type == Imf::HALF) halves.assign(values, values + count);
    const std::size_t size = type == Imf::HALF ? sizeof(half) : sizeof(float);
    char* base = type == Imf::HALF ? reinterpret_cast<char*>(halves.data())
                                   : const_cast<char*>(reinterpret_cast<const char*>(values));  // only read
    Imf::FrameBuffer frame;
    for (int c = 0; c < channels; ++c) {
      header.channels().insert(names[c], Imf::Channel(type));
      frame.insert(names[c], Imf::Slice(type, base + size * std::size_t(c), size * std::size_t(channels),
                                        size * std::size_t(channels) * std::size_t(width)));
    }
    Imf::OutputFile file(tmp.c_str(), header, exr_threads());
    file.setFrameBuffer(frame);
    file.writePixels(height);
  } catch (const std::exception& e) {
    throw RunError(path.string() + ": " + e.what());
  }
}

Image read_png(const std::filesystem::path& path) {
  File file(std::fopen(path.c_str(), "rb"));
  if (!file) throw InputError(path.string(), "", std::string("cannot read image: ") + std::strerror(errno));
  PngPixels px;
  PngMessage message;
  if (!read_png_pixels(file.get(), px, message))
    throw InputError(path.string(), "", std::string("cannot decode PNG: ") + message.text);
  if (px.width < 1 || px.height < 1) throw InputError(path.string(), "", "unsupported image size");
  Image image(px.width, px.height);
  const std::size_t n = std::size_t(px.width) * std::size_t(px.height), nc = std::size_t(px.channels);
  auto sample = [&](std::size_t i) {
    if (px.bit_depth == 16) {
      std::uint16_t v;
      std::memcpy(&v, &px.bytes[2 * i], 2);
      return float(v) * (1.0f / 65535);
    }
    return float(px.bytes[i]) * (1.0f / 255);  // v * (1 / max) in float, as OpenImageIO read them
  };
  for (std::size_t p = 0; p < n; ++p) {
    float* dst = &image.rgba[4 * p];
    const std::size_t s = p * nc;
    if (nc >= 3) dst[0] = sample(s), dst[1] = sample(s + 1), dst[2] = sample(s + 2);
    else dst[0] = dst[1] = dst[2] = sample(s);
    dst[3] = nc == 4 ? sample(s + 3) : (nc == 2 ? sample(s + 1) : 1.0f);
  }
  return image;
}

Image read_exr(const std::filesystem::path& path) {
  try {
    Imf::InputFile file(path.c_str(), exr_threads());
    const Imath::Box2i window = file.header().dataWindow();
    const long width = long(window.max.x) - window.min.x + 1, height = long(window.max.y) - window.min.y + 1;
    if (width < 1 || height < 1 || width > max_side || height > max_side)
      throw InputError(path.string(), "", "unsupported image size");
    io::check_memory(path.string(), "", 16.0 * double(width) * double(height), "the image");
    const Imf::ChannelList& channels = file.header().channels();
    const bool rgb = channels.findChannel("R") && channels.findChannel("G") && channels.findChannel("B");
    if (!rgb && !channels.findChannel("Y"))
      throw InputError(path.string(), "", "an OpenEXR image needs R, G and B channels (or Y)");
    Image image{int(width), int(height)};
    // Slices address the data window: shift the base so that its corner is pixel 0.
    char* base = (char*)(image.rgba.data()) -
                 (std::ptrdiff_t(window.min.x) + std::ptrdiff_t(window.min.y) * width) * std::ptrdiff_t(4 * sizeof(float));
    const std::size_t xs = 4 * sizeof(float), ys = xs * std::size_t(width);
    Imf::FrameBuffer frame;
    const char* names[3] = {"R", "G", "B"};
    for (int c = 0; c < (rgb ? 3 : 1); ++c)
      frame.insert(rgb ? names[c] : "Y", Imf::Slice(Imf::FLOAT, base + c * sizeof(float), xs, ys, 1, 1, 0.0));
    frame.insert("A", Imf::Slice(Imf::FLOAT, base + 3 * sizeof(float), xs, ys, 1, 1, 1.0));
    file.setFrameBuffer(frame);
    file.readPixels(window.min.y, window.max.y);
    if (!rgb)  // grey: Y went to R
      for (std::size_t p = 0; p < image.rgba.size(); p += 4) image.rgba[p + 1] = image.rgba[p + 2] = image.rgba[p];
    return image;
  } catch (const InputError&) {
    throw;
  } catch (const std::exception& e) {
    throw InputError(path.string(), "", std::string("cannot read OpenEXR image: ") + e.what());
  }
}

}  // namespace

void write_image(const std::filesystem::path& path, const Image& image) {
  const std::string ext = lower_extension(path);
  if (ext != ".png" && ext != ".exr") throw RunError(path.string() + ": images are written as .png or .exr");
  write_via_temp(path, [&](const std::filesystem::path& tmp) {
    if (ext == ".png") write_png(path, tmp, image);
    else write_exr(path, tmp, image.width, image.height, 4, image.rgba.data(), Imf::HALF);
  });
}

void write_float_exr(const std::filesystem::path& path, int width, int height, int channels,
                     const std::vector<float>& values) {
  if (values.size() != std::size_t(width) * height * channels) throw RunError(path.string() + ": wrong data size");
  if (channels < 1 || channels > 4) throw RunError(path.string() + ": 1 to 4 channels");
  write_via_temp(path, [&](const std::filesystem::path& tmp) {
    write_exr(path, tmp, width, height, channels, values.data(), Imf::FLOAT);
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
  const std::string ext = lower_extension(path);
  if (ext == ".png") return read_png(path);
  if (ext == ".exr") return read_exr(path);
  throw InputError(path.string(), "", "not a .png or .exr image (convert it first, e.g. with oiiotool)");
}

}  // namespace flowscene

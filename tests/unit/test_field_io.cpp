// Field file readers and writers: real VTK files, round trips through every writer,
// hand-written files for each format variant, and one InputError (file + place +
// problem) for each kind of bad input.
#include "field/builtin_fields.h"
#include "field/field_spec.h"
#include "field/rectilinear_grid.h"
#include "field/uniform_grid.h"
#include "io/field_io.h"
#include "util/errors.h"

#include "expect_error.h"
#include "temp_dir_test.h"

#include <gtest/gtest.h>
#include <openvdb/io/File.h>
#include <openvdb/io/Stream.h>
#include <openvdb/openvdb.h>
#include <zlib.h>

#include <unistd.h>

#include <bit>
#include <cmath>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <functional>
#include <limits>
#include <sstream>

namespace flowscene {
namespace {

namespace fs = std::filesystem;

// ---- helpers ---------------------------------------------------------------------

class FieldIo : public testing::TempDirTest {};

std::string shared_data(const std::string& relative) {
  return std::string(FLOWSCENE_SHARED_DATA_DIR) + "/" + relative;
}

using testing::expect_input_error;
using testing::expect_usage_error;

std::unique_ptr<Field> read(const std::string& path, const std::map<std::string, std::string>& options = {}) {
  return read_field_file(path, options);
}

// Binary scalars in a chosen byte order.
template <typename T>
void put(std::string& out, T v, bool big_endian) {
  char b[sizeof(T)];
  std::memcpy(b, &v, sizeof(T));
  if (big_endian != (std::endian::native == std::endian::big)) std::reverse(b, b + sizeof(T));
  out.append(b, sizeof(T));
}

// A base64 encoder written for the tests (RFC 4648), independent of the reader's decoder.
std::string base64(const std::string& bytes) {
  static const char* a = "ABCDEFGHIJKLMNOPQRSTUVWXYZabcdefghijklmnopqrstuvwxyz0123456789+/";
  std::string out;
  for (std::size_t i = 0; i < bytes.size(); i += 3) {
    unsigned v = unsigned(static_cast<unsigned char>(bytes[i])) << 16;
    if (i + 1 < bytes.size()) v |= unsigned(static_cast<unsigned char>(bytes[i + 1])) << 8;
    if (i + 2 < bytes.size()) v |= unsigned(static_cast<unsigned char>(bytes[i + 2]));
    out += a[(v >> 18) & 63];
    out += a[(v >> 12) & 63];
    out += i + 1 < bytes.size() ? a[(v >> 6) & 63] : '=';
    out += i + 2 < bytes.size() ? a[v & 63] : '=';
  }
  return out;
}

// The small test field: binary fractions, exact in float and in %.9g text.
std::array<float, 3> small_v(int i, int j, int k) {
  return {float(i) + 0.5f * float(j), -1.25f * float(k) + float(j), 0.125f * float(i * j) - float(k)};
}
// Its values, xyz interleaved, x fastest.
std::vector<float> small_values(int nx, int ny, int nz) {
  std::vector<float> v;
  for (int k = 0; k < nz; ++k)
    for (int j = 0; j < ny; ++j)
      for (int i = 0; i < nx; ++i)
        for (float c : small_v(i, j, k)) v.push_back(c);
  return v;
}
std::string ascii_numbers(const std::vector<float>& v) {
  std::ostringstream s;
  s.precision(9);
  for (std::size_t i = 0; i < v.size(); ++i) s << v[i] << ((i % 3 == 2) ? "\n" : " ");
  return s.str();
}
std::string binary_floats(const std::vector<float>& v, bool big_endian) {
  std::string out;
  for (float f : v) put(out, f, big_endian);
  return out;
}

// Node (i, j, k) of any grid field, as double.
Vec3 node_of(const Field& f, int i, int j, int k) {
  if (const auto* u = dynamic_cast<const UniformGrid*>(&f)) {
    auto v = u->node(i, j, k);
    return {v[0], v[1], v[2]};
  }
  if (const auto* r = dynamic_cast<const RectilinearGridT<float>*>(&f)) return r->node(i, j, k);
  if (const auto* r = dynamic_cast<const RectilinearGridT<double>*>(&f)) return r->node(i, j, k);
  ADD_FAILURE() << "not a grid: " << f.describe();
  return {};
}

void expect_small_field(const Field& f, int nx, int ny, int nz) {
  for (int k = 0; k < nz; ++k)
    for (int j = 0; j < ny; ++j)
      for (int i = 0; i < nx; ++i) {
        const Vec3 v = node_of(f, i, j, k);
        const auto e = small_v(i, j, k);
        ASSERT_EQ(v.x, e[0]) << i << " " << j << " " << k;
        ASSERT_EQ(v.y, e[1]) << i << " " << j << " " << k;
        ASSERT_EQ(v.z, e[2]) << i << " " << j << " " << k;
      }
}

const UniformGrid& as_uniform(const std::unique_ptr<Field>& f) {
  const auto* u = dynamic_cast<const UniformGrid*>(f.get());
  if (!u) throw std::runtime_error("expected a UniformGrid, got " + f->describe());
  return *u;
}

// ---- real files --------------------------------------------------------------------
// They live in ../shared/data beside the project, as they do for CI; a build
// without that folder skips these three tests with the reason rather than failing.

TEST_F(FieldIo, CarotidLegacyBinaryStructuredPoints) {
  const std::string path = shared_data("vtkdata/carotid.vtk");
  if (!fs::exists(path)) GTEST_SKIP() << "shared data not present: " << path;
  auto field = read(path);
  const UniformGrid& g = as_uniform(field);
  EXPECT_EQ(g.dims().nx, 76);
  EXPECT_EQ(g.dims().ny, 49);
  EXPECT_EQ(g.dims().nz, 45);
  EXPECT_EQ(g.origin().x, 100);
  EXPECT_EQ(g.origin().y, 80);
  EXPECT_EQ(g.origin().z, 1);
  EXPECT_EQ(g.bounds().max.x, 175);
  EXPECT_EQ(g.bounds().max.y, 128);
  EXPECT_EQ(g.bounds().max.z, 45);
  double max_speed = 0;
  for (float c : g.data()) {
    ASSERT_TRUE(std::isfinite(c));
    max_speed = std::max(max_speed, double(std::fabs(c)));
  }
  EXPECT_GT(max_speed, 1e-3);
  EXPECT_LT(max_speed, 1e3);

  // Independently: the VECTORS keyword line, then big-endian floats.
  std::ifstream in(path, std::ios::binary);
  std::string bytes((std::istreambuf_iterator<char>(in)), {});
  const std::string key = "VECTORS vectors float\n";
  const std::size_t at = bytes.find(key);
  ASSERT_NE(at, std::string::npos);
  for (std::size_t node : {std::size_t(0), std::size_t(12345), std::size_t(76 * 49 * 45 - 1)}) {
    float v[3];
    for (int c = 0; c < 3; ++c) {
      char b[4];
      std::memcpy(b, bytes.data() + at + key.size() + 12 * node + 4 * std::size_t(c), 4);
      if (std::endian::native == std::endian::little) std::reverse(b, b + 4);
      std::memcpy(&v[c], b, 4);
    }
    const int i = int(node % 76), j = int(node / 76 % 49), k = int(node / (76 * 49));
    auto n = g.node(i, j, k);
    EXPECT_EQ(n[0], v[0]);
    EXPECT_EQ(n[1], v[1]);
    EXPECT_EQ(n[2], v[2]);
  }
  const std::string info = describe_field_file(path);
  for (const char* piece : {"legacy VTK 3.0 BINARY", "76 x 49 x 45", "float32", "scalars", "vectors", "(read)", "|v|"})
    EXPECT_NE(info.find(piece), std::string::npos) << piece << " not in\n" << info;
  // The scalar array is not a vector array.
  expect_usage_error([&] { read(path, {{"vectors", "scalars"}}); }, {"carotid.vtk", "vectors=scalars"});
}

TEST_F(FieldIo, RectGrid2LegacyAsciiRectilinear) {
  const std::string path = shared_data("vtkdata/RectGrid2.vtk");
  if (!fs::exists(path)) GTEST_SKIP() << "shared data not present: " << path;
  auto field = read(path);
  const auto* g = dynamic_cast<const RectilinearGridT<float>*>(field.get());
  ASSERT_NE(g, nullptr) << field->describe();
  ASSERT_EQ(g->nx(), 47);
  ASSERT_EQ(g->ny(), 33);
  ASSERT_EQ(g->nz(), 11);

  // Read the numbers with iostreams, independently of the reader.
  std::ifstream in(path);
  std::vector<double> coords[3];
  std::vector<float> vectors;
  for (std::string word; in >> word;) {
    if (word == "X_COORDINATES" || word == "Y_COORDINATES" || word == "Z_COORDINATES") {
      int n;
      std::string type;
      in >> n >> type;
      auto& c = coords[word[0] - 'X'];
      c.resize(std::size_t(n));
      for (auto& v : c) in >> v;
    } else if (word == "VECTORS") {
      std::string name, type;
      in >> name >> type;
      vectors.resize(3 * 47 * 33 * 11);
      for (auto& v : vectors) in >> v;
    }
  }
  ASSERT_EQ(vectors.size(), std::size_t(3 * 47 * 33 * 11));
  for (int a = 0; a < 3; ++a) {
    ASSERT_EQ(g->coords(a).size(), coords[a].size());
    for (std::size_t i = 0; i < coords[a].size(); ++i) EXPECT_FLOAT_EQ(float(g->coords(a)[i]), float(coords[a][i]));
  }
  EXPECT_NEAR(g->bounds().min.x, -1.22396, 1e-6);
  EXPECT_NEAR(g->bounds().max.x, 1.17188, 1e-6);
  EXPECT_NEAR(g->bounds().min.y, -1.25, 1e-6);
  for (auto [i, j, k] : {std::array<int, 3>{0, 0, 0}, {46, 32, 10}, {13, 7, 5}, {30, 20, 2}}) {
    const std::size_t n = 3 * (std::size_t(i) + 47 * (std::size_t(j) + 33 * std::size_t(k)));
    const Vec3 v = g->node(i, j, k);
    EXPECT_EQ(float(v.x), vectors[n]);
    EXPECT_EQ(float(v.y), vectors[n + 1]);
    EXPECT_EQ(float(v.z), vectors[n + 2]);
  }
  const std::string info = describe_field_file(path);
  EXPECT_NE(info.find("rectilinear 47 x 33 x 11"), std::string::npos) << info;
  EXPECT_NE(info.find("ASCII, RECTILINEAR_GRID"), std::string::npos) << info;
}

TEST_F(FieldIo, UnsupportedRealDatasetTypesSaySo) {
  const std::string fire = shared_data("mayavi/fire_ug.vtu");
  if (!fs::exists(fire)) GTEST_SKIP() << "shared data not present";
  expect_input_error([&] { read(fire); }, {"fire_ug.vtu", "UnstructuredGrid is not supported yet"});
}

// ---- round trips -----------------------------------------------------------------

void expect_same_uniform(const UniformGrid& a, const UniformGrid& b) {
  ASSERT_EQ(a.dims().nx, b.dims().nx);
  ASSERT_EQ(a.dims().ny, b.dims().ny);
  ASSERT_EQ(a.dims().nz, b.dims().nz);
  for (int c = 0; c < 3; ++c) {
    EXPECT_EQ(a.origin()[c], b.origin()[c]);
    EXPECT_EQ(a.spacing()[c], b.spacing()[c]);
  }
  ASSERT_EQ(a.data().size(), b.data().size());
  for (std::size_t i = 0; i < a.data().size(); ++i) {
    if (std::isnan(a.data()[i])) {
      ASSERT_TRUE(std::isnan(b.data()[i])) << i;
      continue;
    }
    ASSERT_EQ(a.data()[i], b.data()[i]) << "value " << i;
  }
}

TEST_F(FieldIo, TornadoRoundTripsThroughEveryUniformFormat) {
  UniformGrid tornado = make_builtin_field("tornado", {{"res", "12"}});
  tornado.set_node(3, 4, 5, {std::numeric_limits<float>::quiet_NaN(), 0, 1});  // a NaN hole survives
  for (const char* ext : {".vti", ".vtk", ".vdb", ".raw"}) {
    SCOPED_TRACE(ext);
    const std::string path = file(std::string("tornado") + ext);
    write_field_file(tornado, path);
    auto back = read(path);
    expect_same_uniform(tornado, as_uniform(back));
    const Sample a = tornado.sample({0.3, 0.6, 0.7}), b = back->sample({0.3, 0.6, 0.7});
    EXPECT_EQ(a.v.x, b.v.x);
    EXPECT_EQ(a.v.z, b.v.z);
  }
  EXPECT_TRUE(fs::exists(file("tornado.raw.json")));
  // No temporaries are left beside the outputs.
  for (const auto& e : fs::directory_iterator(dir_)) EXPECT_NE(e.path().extension(), ".tmp") << e.path();

  // .vtr keeps every coordinate: the same nodes, as a rectilinear grid.
  write_field_file(tornado, file("tornado.vtr"));
  auto vtr = read(file("tornado.vtr"));
  const auto* r = dynamic_cast<const RectilinearGridT<float>*>(vtr.get());
  ASSERT_NE(r, nullptr);
  EXPECT_EQ(r->coords(0)[5], tornado.node_position(5, 0, 0).x);
  EXPECT_EQ(float(r->node(7, 2, 9).y), tornado.node(7, 2, 9)[1]);
}

TEST_F(FieldIo, NonCubicSpacingRoundTripsThroughVdb) {
  UniformGrid g({5, 3, 4}, {-1.5, 2, 0.25}, {0.1, 0.3, 0.7});
  for (int k = 0; k < 4; ++k)
    for (int j = 0; j < 3; ++j)
      for (int i = 0; i < 5; ++i) g.set_node(i, j, k, small_v(i, j, k));
  write_field_file(g, file("g.vdb"));
  auto back = read(file("g.vdb"));
  const UniformGrid& b = as_uniform(back);
  for (int c = 0; c < 3; ++c) {
    EXPECT_DOUBLE_EQ(b.origin()[c], g.origin()[c]);
    EXPECT_DOUBLE_EQ(b.spacing()[c], g.spacing()[c]);
  }
  expect_small_field(b, 5, 3, 4);
}

// Coordinates stretched over six decades, double values that float cannot hold.
RectilinearGridT<double> stretched_grid() {
  const int n = 13;
  std::vector<double> x(n), y{0, 0.1, 0.35, 1.0}, z{-2, -1, 5};
  for (int i = 0; i < n; ++i) x[std::size_t(i)] = 1e-6 * std::pow(10.0, 6.0 * i / (n - 1));
  RectilinearGridT<double> g(x, y, z);
  for (int k = 0; k < g.nz(); ++k)
    for (int j = 0; j < g.ny(); ++j)
      for (int i = 0; i < g.nx(); ++i)
        g.set_node(i, j, k, {std::sin(x[std::size_t(i)] * 1e5) / 3.0, 1.0 / (1 + i + j + k), std::exp(-double(k)) * 1e-300});
  return g;
}

TEST_F(FieldIo, StretchedDoubleRectilinearRoundTrips) {
  const RectilinearGridT<double> g = stretched_grid();
  for (const char* ext : {".vtk", ".raw", ".vtr"}) {
    SCOPED_TRACE(ext);
    const std::string path = file(std::string("stretched") + ext);
    write_field_file(g, path);
    auto back = read(path);
    const auto* b = dynamic_cast<const RectilinearGridT<double>*>(back.get());
    ASSERT_NE(b, nullptr) << back->describe();
    for (int a = 0; a < 3; ++a) EXPECT_EQ(b->coords(a), g.coords(a));
    EXPECT_EQ(b->data(), g.data());
  }
  // Float rectilinear stays float.
  RectilinearGridT<float> f(g.coords(0), g.coords(1), g.coords(2));
  for (std::size_t i = 0; i < f.data().size(); ++i) f.data()[i] = float(g.data()[i]);
  write_field_file(f, file("float.vtk"));
  auto back = read(file("float.vtk"));
  const auto* b = dynamic_cast<const RectilinearGridT<float>*>(back.get());
  ASSERT_NE(b, nullptr);
  EXPECT_EQ(b->data(), f.data());
}

TEST_F(FieldIo, WritersRefuseWhatTheFormatCannotHold) {
  const RectilinearGridT<double> g = stretched_grid();
  expect_usage_error([&] { write_field_file(g, file("s.vdb")); }, {"s.vdb", "uniform"});
  expect_usage_error([&] { write_field_file(g, file("s.vti")); }, {"s.vti", ".vtr"});
  expect_usage_error([&] { write_field_file(g, file("s.xyz")); }, {"s.xyz", "extension"});
  EXPECT_TRUE(fs::is_empty(dir_)) << "a refused write left a file";
}

// ---- hand-written files for each format variant ---------------------------------

// A VTI document around one DataArray element (with or without inline content).
std::string vti(const std::string& root_attributes, const std::string& arrays, const std::string& appended = "",
                const std::string& extent = "0 2 0 1 0 1") {
  std::string s = "<?xml version=\"1.0\"?>\n<!-- hand-written -->\n<VTKFile type=\"ImageData\" version=\"1.0\" " +
                  root_attributes + ">\n  <ImageData WholeExtent=\"" + extent +
                  "\" Origin=\"1 2 3\" Spacing=\"0.5 0.25 2\">\n    <Piece Extent=\"" + extent +
                  "\">\n      <PointData Scalars=\"s\" Vectors=\"v\">\n" + arrays +
                  "      </PointData>\n      <CellData></CellData>\n    </Piece>\n  </ImageData>\n";
  if (!appended.empty()) s += "  <AppendedData encoding=\"" + appended;
  else s += "</VTKFile>\n";
  return s;
}

void expect_small_vti(const Field& f) {
  const auto* u = dynamic_cast<const UniformGrid*>(&f);
  ASSERT_NE(u, nullptr) << f.describe();
  EXPECT_EQ(u->dims().nx, 3);
  EXPECT_EQ(u->dims().ny, 2);
  EXPECT_EQ(u->dims().nz, 2);
  EXPECT_EQ(u->origin().x, 1);
  EXPECT_EQ(u->spacing().z, 2);
  expect_small_field(f, 3, 2, 2);
}

TEST_F(FieldIo, VtiAscii) {
  const auto v = small_values(3, 2, 2);
  const std::string arrays =
      "        <DataArray type=\"Float32\" Name=\"s\" format=\"ascii\">1 2 3 4 5 6 7 8 9 10 11 12</DataArray>\n"
      "        <DataArray type=\"Float32\" Name=\"v\" NumberOfComponents=\"3\" format=\"ascii\">\n" +
      ascii_numbers(v) + "        </DataArray>\n";
  auto f = read(write("a.vti", vti("byte_order=\"LittleEndian\"", arrays)));
  expect_small_vti(*f);
}

TEST_F(FieldIo, VtiInlineBase64) {
  const auto v = small_values(3, 2, 2);
  std::string payload;
  put(payload, std::uint32_t(v.size() * 4), false);  // header_type UInt32 (the default)
  payload += binary_floats(v, false);
  const std::string arrays = "        <DataArray type=\"Float32\" Name=\"v\" NumberOfComponents=\"3\" format=\"binary\">\n" +
                             base64(payload) + "\n        </DataArray>\n";
  auto f = read(write("b.vti", vti("byte_order=\"LittleEndian\"", arrays)));
  expect_small_vti(*f);
}

TEST_F(FieldIo, VtiInlineBase64BigEndianDouble) {
  const auto v = small_values(3, 2, 2);
  std::string payload;
  put(payload, std::uint64_t(v.size() * 8), true);
  for (float x : v) put(payload, double(x), true);
  const std::string arrays = "        <DataArray type=\"Float64\" Name=\"v\" NumberOfComponents=\"3\" format=\"binary\">" +
                             base64(payload) + "</DataArray>\n";
  auto f = read(write("be.vti", vti("byte_order=\"BigEndian\" header_type=\"UInt64\"", arrays)));
  // Float64 storage: a rectilinear grid of doubles with uniform coordinates.
  const auto* r = dynamic_cast<const RectilinearGridT<double>*>(f.get());
  ASSERT_NE(r, nullptr) << f->describe();
  EXPECT_EQ(r->coords(1)[1], 2.25);
  expect_small_field(*f, 3, 2, 2);
}

TEST_F(FieldIo, VtiAppendedRaw) {
  const auto v = small_values(3, 2, 2);
  std::string data;
  put(data, std::uint32_t(12 * 4), false);  // the scalars, skipped
  for (int i = 0; i < 12; ++i) put(data, std::int32_t(i), false);
  const std::size_t offset = data.size();
  put(data, std::uint32_t(v.size() * 4), false);
  data += binary_floats(v, false);
  const std::string arrays =
      "        <DataArray type=\"Int32\" Name=\"s\" format=\"appended\" offset=\"0\"/>\n"
      "        <DataArray type=\"Float32\" Name=\"v\" NumberOfComponents=\"3\" format=\"appended\" offset=\"" +
      std::to_string(offset) + "\"/>\n";
  auto f = read(write("r.vti", vti("byte_order=\"LittleEndian\"", arrays, "raw\">\n   _" + data + "\n  </AppendedData>\n</VTKFile>\n")));
  expect_small_vti(*f);
  const std::string info = describe_field_file(file("r.vti"));
  EXPECT_NE(info.find("appended raw"), std::string::npos) << info;
  EXPECT_NE(info.find("v: point Float32, 3 components (read)"), std::string::npos) << info;
}

TEST_F(FieldIo, VtiAppendedBase64) {
  const auto v = small_values(3, 2, 2);
  std::string scalars;
  put(scalars, std::uint64_t(12 * 8), false);
  for (int i = 0; i < 12; ++i) put(scalars, double(i), false);
  std::string vectors;
  put(vectors, std::uint64_t(v.size() * 4), false);
  vectors += binary_floats(v, false);
  const std::string a = base64(scalars), b = base64(vectors);
  const std::string arrays =
      "        <DataArray type=\"Float64\" Name=\"s\" format=\"appended\" offset=\"0\"/>\n"
      "        <DataArray type=\"Float32\" Name=\"v\" NumberOfComponents=\"3\" format=\"appended\" offset=\"" +
      std::to_string(a.size()) + "\"/>\n";
  auto f = read(write("a64.vti", vti("byte_order=\"LittleEndian\" header_type=\"UInt64\"", arrays,
                                     "base64\">\n   _" + a + b + "\n  </AppendedData>\n</VTKFile>\n")));
  expect_small_vti(*f);
}

// vtkZLibDataCompressor blocks: nblocks, block size, last block size, compressed sizes.
std::string zlib_blocks(const std::string& raw, std::size_t block, bool header64, bool big_endian) {
  std::vector<std::string> blocks;
  for (std::size_t at = 0; at < raw.size(); at += block) {
    const std::string piece = raw.substr(at, block);
    uLongf size = compressBound(uLong(piece.size()));
    std::string c(size, '\0');
    EXPECT_EQ(compress(reinterpret_cast<Bytef*>(c.data()), &size, reinterpret_cast<const Bytef*>(piece.data()),
                       uLong(piece.size())),
              Z_OK);
    c.resize(size);
    blocks.push_back(c);
  }
  std::string header;
  auto word = [&](std::uint64_t w) {
    if (header64) put(header, w, big_endian);
    else put(header, std::uint32_t(w), big_endian);
  };
  word(blocks.size());
  word(block);
  word(raw.size() % block);  // 0: the last block is full
  for (const auto& b : blocks) word(b.size());
  std::string out = header;
  for (const auto& b : blocks) out += b;
  return out;
}

TEST_F(FieldIo, VtiZlibAppendedRaw) {
  const auto v = small_values(3, 2, 2);
  const std::string data = zlib_blocks(binary_floats(v, false), 40, true, false);  // 144 bytes: 4 blocks
  const std::string arrays =
      "        <DataArray type=\"Float32\" Name=\"v\" NumberOfComponents=\"3\" format=\"appended\" offset=\"0\"/>\n";
  auto f = read(write("z.vti", vti("byte_order=\"LittleEndian\" header_type=\"UInt64\" compressor=\"vtkZLibDataCompressor\"",
                                   arrays, "raw\">_" + data + "</AppendedData></VTKFile>")));
  expect_small_vti(*f);
  EXPECT_NE(describe_field_file(file("z.vti")).find("zlib"), std::string::npos);
}

TEST_F(FieldIo, VtiZlibInlineBase64HeaderEncodedApart) {
  const auto v = small_values(3, 2, 2);
  const std::string raw = binary_floats(v, true);
  const std::string all = zlib_blocks(raw, 48, false, true);  // exactly 3 full blocks
  const std::size_t header = 4 * (3 + 3);
  // As VTK writes it: the header is base64-encoded on its own, then the blocks.
  const std::string text = base64(all.substr(0, header)) + base64(all.substr(header));
  const std::string arrays = "        <DataArray type=\"Float32\" Name=\"v\" NumberOfComponents=\"3\" format=\"binary\">" +
                             text + "</DataArray>\n";
  auto f = read(write("zb.vti", vti("byte_order=\"BigEndian\" compressor=\"vtkZLibDataCompressor\"", arrays)));
  expect_small_vti(*f);
}

TEST_F(FieldIo, VtiExtentOffsetAndTwoPieces) {
  // WholeExtent 2..4: node (2, 0, 0) of the extent sits at Origin + 2 * Spacing.
  const auto v = small_values(3, 2, 2);
  auto piece = [&](int z) {
    std::vector<float> part(v.begin() + 18 * z, v.begin() + 18 * (z + 1));
    return "    <Piece Extent=\"2 4 0 1 " + std::to_string(z) + " " + std::to_string(z) +
           "\"><PointData><DataArray type=\"Float32\" Name=\"vel\" NumberOfComponents=\"3\" format=\"ascii\">" +
           ascii_numbers(part) + "</DataArray></PointData></Piece>\n";
  };
  const std::string doc =
      "<VTKFile type=\"ImageData\" byte_order=\"LittleEndian\">\n<ImageData WholeExtent=\"2 4 0 1 0 1\" Origin=\"1 2 3\" "
      "Spacing=\"0.5 0.25 2\">\n" + piece(1) + piece(0) + "</ImageData></VTKFile>";
  auto f = read(write("p.vti", doc));
  const UniformGrid& u = as_uniform(f);
  EXPECT_EQ(u.origin().x, 2.0);
  expect_small_field(u, 3, 2, 2);
}

TEST_F(FieldIo, VtrAscii) {
  const auto v = small_values(3, 2, 2);
  const std::string doc =
      "<VTKFile type=\"RectilinearGrid\" version=\"0.1\" byte_order=\"LittleEndian\">\n"
      "<RectilinearGrid WholeExtent=\"0 2 0 1 0 1\"><Piece Extent=\"0 2 0 1 0 1\">\n"
      "<PointData><DataArray type=\"Float64\" Name=\"u\" NumberOfComponents=\"3\" format=\"ascii\">" +
      ascii_numbers(v) +
      "</DataArray></PointData>\n<Coordinates>\n"
      "<DataArray type=\"Float64\" format=\"ascii\">0 1e-6 1</DataArray>\n"
      "<DataArray type=\"Int32\" format=\"ascii\">-5 7</DataArray>\n"
      "<DataArray type=\"Float32\" format=\"ascii\">0.5 0.75</DataArray>\n"
      "</Coordinates></Piece></RectilinearGrid></VTKFile>\n";
  auto f = read(write("r.vtr", doc));
  const auto* r = dynamic_cast<const RectilinearGridT<double>*>(f.get());
  ASSERT_NE(r, nullptr);
  EXPECT_EQ(r->coords(0)[1], 1e-6);
  EXPECT_EQ(r->coords(1)[0], -5);
  expect_small_field(*f, 3, 2, 2);
}

// A legacy file with every kind of attribute the reader must walk over.
std::string legacy_ascii(const std::string& version) {
  const auto v = small_values(3, 2, 2);
  std::string s = "# vtk DataFile Version " + version + "\nhand written\nASCII\n\nDATASET STRUCTURED_POINTS\n";
  s += version == "1.0" ? "DIMENSIONS 3 2 2\nASPECT_RATIO 0.5 0.25 2\nORIGIN 1 2 3\n"
                        : "DIMENSIONS 3 2 2\nORIGIN 1 2 3\nSPACING 0.5 0.25 2\n";
  s += "CELL_DATA 2\nSCALARS cellid int 1\nLOOKUP_TABLE default\n7 8\n";
  s += "POINT_DATA 12\nSCALARS temp float 2\nLOOKUP_TABLE my_table\n";
  for (int i = 0; i < 24; ++i) s += std::to_string(i) + (i % 6 == 5 ? "\n" : " ");
  s += "LOOKUP_TABLE my_table 2\n0 0 0 1  1 1 1 1\n";
  s += "COLOR_SCALARS rgb 3\n";
  for (int i = 0; i < 12; ++i) s += "0.1 0.2 0.3\n";
  s += "FIELD FieldData 2\nids 1 12 int\n0 1 2 3 4 5 6 7 8 9 10 11\nflow%20speed 3 12 double\n";
  for (int i = 0; i < 36; ++i) s += "-1 ";
  s += "\nNORMALS normals float\n";
  for (int i = 0; i < 12; ++i) s += "0 0 1\n";
  s += "TEXTURE_COORDINATES tc 2 float\n";
  for (int i = 0; i < 12; ++i) s += "0.5 0.5\n";
  s += "VECTORS velocity float\n" + ascii_numbers(v);
  s += "TENSORS stress float\n";
  for (int i = 0; i < 12 * 9; ++i) s += "0 ";
  s += "\n";
  return s;
}

TEST_F(FieldIo, LegacyAsciiAllAttributeKinds) {
  for (const char* version : {"1.0", "2.0", "3.0", "4.2"}) {
    SCOPED_TRACE(version);
    auto f = read(write("a.vtk", legacy_ascii(version)));
    const UniformGrid& u = as_uniform(f);
    EXPECT_EQ(u.origin().y, 2);
    EXPECT_EQ(u.spacing().x, 0.5);
    expect_small_field(u, 3, 2, 2);
  }
  // A FIELD array with three components can be chosen by name (%20 decoded).
  auto f = read(file("a.vtk"), {{"vectors", "flow speed"}});
  EXPECT_EQ(node_of(*f, 1, 1, 1).z, -1.0);  // double storage: rectilinear of doubles
  auto n = read(file("a.vtk"), {{"vectors", "normals"}});
  EXPECT_EQ(as_uniform(n).node(2, 1, 0)[2], 1.0f);
  const std::string info = describe_field_file(file("a.vtk"));
  EXPECT_NE(info.find("velocity: point VECTORS, float, 3 components (read)"), std::string::npos) << info;
  EXPECT_NE(info.find("cellid: cell SCALARS"), std::string::npos) << info;
}

TEST_F(FieldIo, LegacyBinaryRectilinearWithMetadata) {
  // 5.1 BINARY: binary SCALARS, a FIELD array and METADATA blocks before the double VECTORS.
  const auto v = small_values(3, 2, 2);
  std::string s = "# vtk DataFile Version 5.1\nbinary\nBINARY\nDATASET RECTILINEAR_GRID\nDIMENSIONS 3 2 2\n";
  s += "X_COORDINATES 3 float\n";
  for (float x : {0.0f, 1e-3f, 1.0f}) put(s, x, true);
  s += "\nY_COORDINATES 2 double\n";
  for (double y : {-1.0, 1.0}) put(s, y, true);
  s += "\nZ_COORDINATES 2 int\n";
  for (std::int32_t z : {10, 20}) put(s, z, true);
  s += "\nPOINT_DATA 12\nSCALARS flags unsigned_char\nLOOKUP_TABLE default\n";
  for (int i = 0; i < 12; ++i) s += char(i == 5 ? '\n' : 'A' + i);  // bytes that look like text
  s += "\nMETADATA\nINFORMATION 1\nNAME L2_NORM_RANGE LOCATION vtkDataArray\nDATA 2 0 11\n\n";
  s += "FIELD FieldData 1\nbig 2 12 double\n";
  for (int i = 0; i < 24; ++i) put(s, 1e300, true);
  s += "\nMETADATA\nCOMPONENT_NAMES\na\nb\n\n";
  s += "VECTORS velocity double\n";
  for (float x : v) put(s, double(x), true);
  s += "\nMETADATA\nINFORMATION 0\n\n";
  auto f = read(write("b.vtk", s));
  const auto* r = dynamic_cast<const RectilinearGridT<double>*>(f.get());
  ASSERT_NE(r, nullptr) << f->describe();
  EXPECT_EQ(r->coords(0)[1], double(1e-3f));
  EXPECT_EQ(r->coords(2)[1], 20);
  expect_small_field(*f, 3, 2, 2);
}

TEST_F(FieldIo, LegacyVectorsOptionPicksAmongSeveral) {
  std::string s = "# vtk DataFile Version 3.0\nx\nASCII\nDATASET STRUCTURED_POINTS\nDIMENSIONS 2 1 1\n"
                  "POINT_DATA 2\nVECTORS first float\n1 1 1 2 2 2\nVECTORS second double\n3 3 3 nan 4 4\n";
  const std::string path = write("two.vtk", s);
  EXPECT_EQ(node_of(*read(path), 1, 0, 0).x, 2);
  auto second = read(path, {{"vectors", "second"}});
  EXPECT_TRUE(std::isnan(node_of(*second, 1, 0, 0).x));  // NaN holes are data, not errors
  expect_usage_error([&] { read(path, {{"vectors", "third"}}); }, {"two.vtk", "third", "first, second"});
  expect_usage_error([&] { read(path, {{"vector", "first"}}); }, {"two.vtk", "unknown option 'vector'"});
}

TEST_F(FieldIo, Seed001TextFormat) {
  // Li 2002 sec. 3.2: nx ny nz, the ranges, then vector l = k*nx*ny + j*nx + i.
  const auto v = small_values(3, 2, 2);
  const std::string text = "3 2 2\n1 2\n2 2.25\n3 5\n" + ascii_numbers(v) + "\n\n";
  for (const char* name : {"li.txt", "li.dat", "li.field"}) {
    SCOPED_TRACE(name);
    auto f = read(write(name, text));
    const UniformGrid& u = as_uniform(f);
    EXPECT_EQ(u.spacing().x, 0.5);
    EXPECT_EQ(u.spacing().y, 0.25);
    EXPECT_EQ(u.spacing().z, 2);
    EXPECT_EQ(u.bounds().max.x, 2);
    expect_small_field(u, 3, 2, 2);
  }
  // The same file through a field spec, as the command line reads it.
  auto f = load_field(parse_field_spec(file("li.txt")));
  EXPECT_EQ(f->kind(), GridKind::uniform);
  expect_usage_error([&] { read(file("li.txt"), {{"vectors", "v"}}); }, {"li.txt", "unknown option 'vectors'"});
}

TEST_F(FieldIo, RawSidecarVariants) {
  const auto v = small_values(3, 2, 2);
  // Big-endian float64 with per-axis coordinates, sidecar named FILE.json.
  std::string bytes;
  for (float x : v) put(bytes, double(x), true);
  write("c.raw", bytes);
  write("c.json", R"({"dims": [3, 2, 2], "x": [0, 1e-9, 1], "y": [0, 1], "z": [-1, 0],
                     "dtype": "float64", "byte_order": "big", "comment": "hand written"})");
  auto f = read(file("c.raw"));
  const auto* r = dynamic_cast<const RectilinearGridT<double>*>(f.get());
  ASSERT_NE(r, nullptr);
  EXPECT_EQ(r->coords(0)[1], 1e-9);
  expect_small_field(*f, 3, 2, 2);
  // Little-endian float32 on a uniform grid: FILE.raw.json wins.
  write("u.raw", binary_floats(v, false));
  write("u.raw.json", R"({"dims": [3, 2, 2], "origin": [1, 2, 3], "spacing": [0.5, 0.25, 2], "dtype": "float32"})");
  write("u.json", "not used");
  expect_small_vti(*read(file("u.raw")));
}

TEST_F(FieldIo, VdbSparseGridBackgroundAndGridOption) {
  openvdb::initialize();
  auto other = openvdb::FloatGrid::create(0.0f);
  other->setName("density");
  other->tree().setValueOn(openvdb::Coord(0, 0, 0), 1.0f);
  auto a = openvdb::Vec3SGrid::create(openvdb::Vec3f(0.0f));
  a->setName("first");
  a->tree().setValueOn(openvdb::Coord(0, 0, 0), openvdb::Vec3f(1, 1, 1));
  auto b = openvdb::Vec3SGrid::create(openvdb::Vec3f(7, 8, 9));  // the background fills the box
  b->setName("wind");
  b->setTransform(openvdb::math::Transform::createLinearTransform(0.5));
  b->tree().setValueOn(openvdb::Coord(-1, 2, 3), openvdb::Vec3f(1, 2, 3));
  b->tree().setValueOn(openvdb::Coord(1, 3, 3), openvdb::Vec3f(4, 5, 6));
  b->tree().setValueOff(openvdb::Coord(0, 2, 3), openvdb::Vec3f(-1, -1, -1));  // inactive: background
  {
    openvdb::io::File out(file("s.vdb"));
    out.write(openvdb::GridPtrVec{other, a, b});
  }
  EXPECT_EQ(node_of(*read(file("s.vdb")), 0, 0, 0).x, 1);  // the first Vec3SGrid
  auto f = read(file("s.vdb"), {{"grid", "wind"}});
  const UniformGrid& u = as_uniform(f);
  EXPECT_EQ(u.dims().nx, 3);
  EXPECT_EQ(u.dims().ny, 2);
  EXPECT_EQ(u.dims().nz, 1);
  EXPECT_EQ(u.origin().x, -0.5);
  EXPECT_EQ(u.origin().y, 1.0);
  EXPECT_EQ(u.spacing().y, 0.5);
  EXPECT_EQ(u.node(0, 0, 0)[1], 2);
  EXPECT_EQ(u.node(2, 1, 0)[2], 6);
  EXPECT_EQ(u.node(1, 0, 0)[0], 7);
  EXPECT_EQ(u.node(0, 1, 0)[2], 9);
  expect_input_error([&] { read(file("s.vdb"), {{"grid", "density"}}); }, {"s.vdb", "grid 'density'", "not a Vec3SGrid"});
  expect_usage_error([&] { read(file("s.vdb"), {{"grid", "nope"}}); }, {"s.vdb", "grid=nope", "wind"});

  // A grid sharing another's tree is written as an instance (its block offset 0):
  // the file's layout check once refused it as out of order.
  openvdb::GridBase::Ptr twin = b->copyGrid();
  twin->setName("twin");
  {
    openvdb::io::File out(file("twin.vdb"));
    out.write(openvdb::GridPtrVec{b, twin});
  }
  EXPECT_EQ(as_uniform(read(file("twin.vdb"), {{"grid", "twin"}})).node(2, 1, 0)[2], 6);

  // A rotated transform cannot become a uniform grid.
  auto rotated = openvdb::Vec3SGrid::create(openvdb::Vec3f(0.0f));
  auto xf = openvdb::math::Transform::createLinearTransform(1.0);
  xf->postRotate(0.3, openvdb::math::Z_AXIS);
  rotated->setTransform(xf);
  rotated->tree().setValueOn(openvdb::Coord(0, 0, 0), openvdb::Vec3f(1, 1, 1));
  {
    openvdb::io::File out(file("rot.vdb"));
    out.write(openvdb::GridPtrVec{rotated});
  }
  expect_input_error([&] { read(file("rot.vdb")); }, {"rot.vdb", "rotates"});
}

// ---- bad input: one InputError naming the file, the place and the problem -------

TEST_F(FieldIo, BadTextGrids) {
  const std::string head = "2 1 1\n0 1\n0 0\n0 0\n";
  auto bad = [&](const std::string& name, const std::string& text, std::initializer_list<std::string> pieces) {
    SCOPED_TRACE(name);
    write(name, text);
    expect_input_error([&] { read(file(name)); }, pieces);
  };
  bad("trunc.txt", head + "1 2 3\n", {"trunc.txt", "line 6", "1 of 2 vectors"});
  bad("word.txt", head + "1 2 3\n4 five 6\n", {"word.txt", "line 6", "'five' is not a number"});
  bad("count.txt", head + "1 2 3\n4 5\n", {"count.txt", "line 6", "found 2"});
  bad("extra.txt", head + "1 2 3\n4 5 6\n7 8 9\n", {"extra.txt", "line 7", "more data"});
  bad("neg.txt", "2 -1 1\n", {"neg.txt", "line 1", "at least 1"});
  bad("huge.txt", "100000 100000 100000\n0 1\n0 1\n0 1\n", {"huge.txt", "line 1", "memory"});
  bad("frac.txt", "2.5 1 1\n", {"frac.txt", "line 1", "whole number"});
  bad("range.txt", "2 1 1\n1 0\n0 0\n0 0\n1 2 3\n4 5 6\n", {"range.txt", "line 2", "less than"});
  bad("nanrange.txt", "2 1 1\n0 nan\n", {"nanrange.txt", "line 2", "finite"});
  bad("short.txt", "2 1 1\n0 1\n", {"short.txt", "line 3", "file ends"});
  bad("binary.dat", std::string("\x01\x02\x00\xff", 4), {"binary.dat", "line 1"});
}

TEST_F(FieldIo, BadLegacyVtk) {
  const std::string head = "# vtk DataFile Version 3.0\nt\nASCII\nDATASET STRUCTURED_POINTS\n";
  auto bad = [&](const std::string& name, const std::string& text, std::initializer_list<std::string> pieces) {
    SCOPED_TRACE(name);
    write(name, text);
    expect_input_error([&] { read(file(name)); }, pieces);
  };
  bad("trunc.vtk", head + "DIMENSIONS 2 1 1\nPOINT_DATA 2\nVECTORS v float\n1 2 3 4\n",
      {"trunc.vtk", "line 8", "file ends after 4 of 6"});
  bad("word.vtk", head + "DIMENSIONS 2 1 1\nPOINT_DATA 2\nVECTORS v float\n1 2 3\n4 x 6\n",
      {"word.vtk", "line 9", "'x'"});
  bad("count.vtk", head + "DIMENSIONS 2 1 1\nPOINT_DATA 3\n", {"count.vtk", "line 6", "POINT_DATA 3"});
  bad("neg.vtk", head + "DIMENSIONS 2 0 1\n", {"neg.vtk", "line 5", "at least 1"});
  bad("huge.vtk", head + "DIMENSIONS 2000000 2000000 2000000\n", {"huge.vtk", "line 5", "memory"});
  bad("spacing.vtk", head + "DIMENSIONS 2 1 1\nSPACING -1 1 1\nPOINT_DATA 2\nVECTORS v float\n0 0 0 0 0 0\n",
      {"spacing.vtk", "line 6", "spacing x"});
  bad("version.vtk", "# vtk DataFile Version 6.0\nt\nASCII\n", {"version.vtk", "line 1", "6.0"});
  bad("encoding.vtk", "# vtk DataFile Version 3.0\nt\nTEXT\n", {"encoding.vtk", "line 3", "ASCII or BINARY"});
  bad("grid.vtk", "# vtk DataFile Version 3.0\nt\nASCII\nDATASET POLYDATA\n", {"grid.vtk", "line 4", "POLYDATA is not supported yet"});
  bad("novec.vtk", head + "DIMENSIONS 2 1 1\nPOINT_DATA 2\nSCALARS s float\nLOOKUP_TABLE default\n1 2\n",
      {"novec.vtk", "no VECTORS"});
  bad("inttype.vtk", head + "DIMENSIONS 2 1 1\nPOINT_DATA 2\nVECTORS v int\n1 2 3 4 5 6\n",
      {"inttype.vtk", "line 7", "only float and double"});
  bad("keyword.vtk", head + "DIMENSIONS 2 1 1\nPOINT_DATA 2\nVECTRS v float\n", {"keyword.vtk", "line 7", "VECTRS"});
  const std::string rect = "# vtk DataFile Version 2.0\nt\nASCII\nDATASET RECTILINEAR_GRID\nDIMENSIONS 3 1 1\n";
  bad("order.vtk", rect + "X_COORDINATES 3 float\n0 2 1\n", {"order.vtk", "line 6", "increase strictly"});
  bad("nancoord.vtk", rect + "X_COORDINATES 3 float\n0 nan 1\n", {"nancoord.vtk", "line 6", "not finite"});
  bad("xcount.vtk", rect + "X_COORDINATES 4 float\n0 1 2 3\n", {"xcount.vtk", "line 6", "DIMENSIONS says 3"});
  // Binary: byte offsets once binary data has begun.
  std::string b = "# vtk DataFile Version 3.0\nt\nBINARY\nDATASET STRUCTURED_POINTS\nDIMENSIONS 2 1 1\n"
                  "POINT_DATA 2\nSCALARS s float\nLOOKUP_TABLE default\n";
  const std::size_t scalars_at = b.size();
  b += std::string(8, '\0') + "\nVECTORS v float\n";
  const std::size_t vectors_at = b.size();
  bad("bintrunc.vtk", b + std::string(20, '\0'),
      {"bintrunc.vtk", "byte " + std::to_string(vectors_at), "needs 24 bytes", "truncated"});
  bad("binscalars.vtk", b.substr(0, scalars_at + 5), {"binscalars.vtk", "byte " + std::to_string(scalars_at)});
  std::string cells = "# vtk DataFile Version 3.0\nt\nBINARY\nDATASET STRUCTURED_POINTS\nDIMENSIONS 2 1 1\n"
                      "CELL_DATA 1000000000000\nSCALARS s double\nLOOKUP_TABLE default\n";
  bad("bincells.vtk", cells + "xx", {"bincells.vtk", "byte " + std::to_string(cells.size()), "8000000000000 bytes"});
}

TEST_F(FieldIo, BadVtkXml) {
  const std::string vec = "        <DataArray type=\"Float32\" Name=\"v\" NumberOfComponents=\"3\" ";
  auto bad = [&](const std::string& name, const std::string& text, std::initializer_list<std::string> pieces) {
    SCOPED_TRACE(name);
    write(name, text);
    expect_input_error([&] { read(file(name)); }, pieces);
  };
  const auto v = small_values(3, 2, 2);
  bad("count.vti", vti("", vec + "format=\"ascii\">1 2 3</DataArray>\n"), {"count.vti", "line 7", "3 values, expected 36"});
  bad("word.vti", vti("", vec + "format=\"ascii\">1 2\n3 four</DataArray>\n"), {"word.vti", "line 8", "'four'"});
  bad("tag.vti", "<VTKFile type=\"ImageData\">\n<ImageData WholeExtent=\"0 1 0 0 0 0>\n", {"tag.vti", "line 2", "malformed XML"});
  bad("root.vti", "<?xml version=\"1.0\"?>\n<Html/>", {"root.vti", "line 2", "not a VTK XML file"});
  bad("huge.vti", vti("", "", "", "0 1999999 0 1999999 0 1999999"), {"huge.vti", "line 4", "memory"});
  bad("extent.vti", vti("", "", "", "0 -3 0 1 0 1"), {"extent.vti", "line 4", "ends before it starts"});
  bad("compressor.vti", vti("compressor=\"vtkLZ4DataCompressor\"", ""), {"compressor.vti", "line 3", "vtkLZ4DataCompressor"});
  bad("direction.vti",
      "<VTKFile type=\"ImageData\">\n<ImageData WholeExtent=\"0 1 0 0 0 0\" Direction=\"0 1 0 1 0 0 0 0 1\">",
      {"direction.vti", "line 2", "Direction"});
  bad("nopiece.vti", "<VTKFile type=\"ImageData\"><ImageData WholeExtent=\"0 1 0 0 0 0\"></ImageData></VTKFile>",
      {"nopiece.vti", "no <Piece>"});

  // Base64: a character outside the alphabet, at its byte offset.
  std::string payload;
  put(payload, std::uint32_t(v.size() * 4), false);
  payload += binary_floats(v, false);
  std::string text = base64(payload);
  text[10] = '*';
  const std::string doc64 = vti("", vec + "format=\"binary\">" + text + "</DataArray>\n");
  bad("base64.vti", doc64, {"base64.vti", "byte " + std::to_string(doc64.find('*')), "invalid base64"});
  // The header disagrees with the extent.
  std::string wrong;
  put(wrong, std::uint32_t(40), false);
  wrong += std::string(40, '\0');
  bad("header.vti", vti("", vec + "format=\"binary\">" + base64(wrong) + "</DataArray>\n"),
      {"header.vti", "byte", "header says 40 bytes, the extent needs 144"});
  // Appended raw data cut short.
  const std::string arrays = vec + "format=\"appended\" offset=\"0\"/>\n";
  std::string head = vti("", arrays, "raw\">\n   _");
  std::string cut;
  put(cut, std::uint32_t(144), false);
  cut += std::string(100, '\0');
  bad("cut.vti", head + cut, {"cut.vti", "byte " + std::to_string(head.size() + 4), "truncated"});
  bad("offset.vti", vti("", vec + "format=\"appended\" offset=\"9999\"/>\n", "raw\">_" + cut),
      {"offset.vti", "line 7", "offset 9999"});
  bad("noappended.vti", vti("", arrays), {"noappended.vti", "no <AppendedData>"});
  // zlib: a block that does not inflate, absurd block counts, wrong totals.
  std::string z = zlib_blocks(binary_floats(v, false), 40, false, false);
  z[4 * 7 + 2] ^= 0x55;  // inside the first compressed block
  const std::string zhead = vti("compressor=\"vtkZLibDataCompressor\"", arrays, "raw\">_");
  bad("zlib.vti", zhead + z, {"zlib.vti", "byte " + std::to_string(zhead.size() + 4 * 7), "zlib block 0"});
  std::string blocks;
  put(blocks, std::uint32_t(0x7fffffff), false);
  put(blocks, std::uint32_t(40), false);
  bad("blocks.vti", zhead + blocks, {"blocks.vti", "byte " + std::to_string(zhead.size()), "2147483647 blocks"});
  std::string total;
  for (std::uint32_t w : {1u, 1u << 30, 0u, 10u}) put(total, w, false);
  bad("total.vti", zhead + total + std::string(10, 'x'), {"total.vti", "the extent needs 144"});
  const std::string rect = "<VTKFile type=\"RectilinearGrid\"><RectilinearGrid WholeExtent=\"0 1 0 0 0 0\">"
                           "<Piece Extent=\"0 1 0 0 0 0\"><PointData><DataArray type=\"Float32\" Name=\"v\" "
                           "NumberOfComponents=\"3\" format=\"ascii\">1 2 3 4 5 6</DataArray></PointData>\n<Coordinates>\n"
                           "<DataArray type=\"Float32\" format=\"ascii\">1 1</DataArray>\n"
                           "<DataArray type=\"Float32\" format=\"ascii\">0</DataArray>\n"
                           "<DataArray type=\"Float32\" format=\"ascii\">0</DataArray></Coordinates></Piece>"
                           "</RectilinearGrid></VTKFile>";
  bad("coords.vtr", rect, {"coords.vtr", "line 3", "increase strictly"});
}

TEST_F(FieldIo, BadRawSidecars) {
  auto bad = [&](const std::string& json, std::size_t bytes, std::initializer_list<std::string> pieces) {
    SCOPED_TRACE(json);
    write("f.raw", std::string(bytes, '\0'));
    write("f.raw.json", json);
    expect_input_error([&] { read(file("f.raw")); }, pieces);
  };
  const std::string ok = R"("dims": [2, 1, 1], "dtype": "float32")";
  bad("{" + ok + "}", 20, {"f.raw", "byte 20", "need 24", "truncated"});
  bad("{" + ok + "}", 30, {"f.raw", "byte 24", "6 bytes more"});
  bad("{\"dims\": [2, 1, 1], \"dtype\": \"float32\",}", 24, {"f.raw.json", "byte", "not valid JSON"});
  bad(R"({"dtype": "float32"})", 24, {"f.raw.json", "key 'dims'", "missing"});
  bad(R"({"dims": [2, -1, 1], "dtype": "float32"})", 24, {"f.raw.json", "key 'dims'", "at least 1"});
  bad(R"({"dims": [2, 1.5, 1], "dtype": "float32"})", 24, {"f.raw.json", "key 'dims'", "whole number"});
  bad(R"({"dims": [100000, 100000, 100000], "dtype": "float32"})", 24, {"f.raw.json", "key 'dims'", "memory"});
  bad(R"({"dims": [2, 1, 1], "dtype": "int8"})", 24, {"f.raw.json", "key 'dtype'"});
  bad(R"({"dims": [2, 1, 1], "dtype": "float32", "byte_order": "middle"})", 24, {"f.raw.json", "key 'byte_order'"});
  bad(R"({"dims": [2, 1, 1], "dtype": "float32", "spacng": [1, 1, 1]})", 24, {"f.raw.json", "key 'spacng'", "unknown key"});
  bad(R"({"dims": [2, 1, 1], "dtype": "float32", "spacing": [0, 1, 1]})", 24, {"f.raw.json", "key 'spacing'", "positive"});
  bad(R"({"dims": [2, 1, 1], "dtype": "float32", "x": [1, 1], "y": [0], "z": [0]})", 24,
      {"f.raw.json", "key 'x'", "increase strictly"});
  bad(R"({"dims": [2, 1, 1], "dtype": "float32", "x": [1, 2, 3], "y": [0], "z": [0]})", 24,
      {"f.raw.json", "key 'x'", "must hold 2"});
  fs::remove(file("f.raw.json"));
  expect_input_error([&] { read(file("f.raw")); }, {"f.raw", "no sidecar"});
}

TEST_F(FieldIo, BadVdbFiles) {
  write_field_file(make_builtin_field("tornado", {{"res", "4"}}), file("t.vdb"));
  std::ifstream in(file("t.vdb"), std::ios::binary);
  const std::string bytes((std::istreambuf_iterator<char>(in)), {});
  // Truncated: the grid descriptor points past the end (OpenVDB would read garbage).
  write("cut.vdb", bytes.substr(0, bytes.size() - 10));
  expect_input_error([&] { read(file("cut.vdb")); }, {"cut.vdb", "byte 65", "truncated"});
  write("cut2.vdb", bytes.substr(0, 30));
  expect_input_error([&] { read(file("cut2.vdb")); }, {"cut2.vdb", "byte 21", "UUID", "truncated"});
  // A corrupt leaf count in the delayed-load metadata (OpenVDB would allocate by it).
  std::string bad = bytes;
  const std::size_t type = bad.find("__delayedload");
  ASSERT_NE(type, std::string::npos);
  const std::size_t count = type + 13 + 4;  // after the type name and the value's size
  bad.replace(count, 4, std::string("\x01\x00\x00\x20", 4));
  write("leaves.vdb", bad);
  expect_input_error([&] { read(file("leaves.vdb")); },
                     {"leaves.vdb", "byte " + std::to_string(count), "536870913 leaves"});
  // A metadata string longer than its grid.
  bad = bytes;
  const std::size_t name = bad.find("file_compression") - 4;
  bad.replace(name, 4, std::string("\xff\xff\xff\x0f", 4));
  write("string.vdb", bad);
  expect_input_error([&] { read(file("string.vdb")); }, {"string.vdb", "byte " + std::to_string(name), "runs past"});
}

// The trees of the grids flowscene reads, walked before OpenVDB reads them: every
// valid file still reads (both compressions, none, half floats, inactive values
// of every kind, tiles, a stream without grid offsets), and each corrupt field
// gets one InputError at its byte.
TEST_F(FieldIo, CorruptVdbTrees) {
  openvdb::initialize();
  const auto bytes_of = [&](const std::string& name) {
    std::ifstream in(file(name), std::ios::binary);
    return std::string((std::istreambuf_iterator<char>(in)), {});
  };
  const auto get64 = [](const std::string& b, std::size_t at) {
    std::int64_t v = 0;
    std::memcpy(&v, &b[at], 8);
    return v;
  };
  const auto set32 = [](std::string b, std::size_t at, std::uint32_t v) {
    std::memcpy(&b[at], &v, 4);
    return b;
  };
  const auto set64 = [](std::string b, std::size_t at, std::int64_t v) {
    std::memcpy(&b[at], &v, 8);
    return b;
  };
  const std::string vec3_type = openvdb::Vec3SGrid::gridType();
  // A one-grid file's buffers start at its descriptor's second offset (after the
  // type name, "_HalfFloat" and all, and an empty instance parent name).
  const auto buffers_at = [&](const std::string& b) {
    const std::size_t type_at = b.find(vec3_type) - 4;
    std::uint32_t type_bytes = 0;
    std::memcpy(&type_bytes, &b[type_at], 4);
    return std::size_t(get64(b, type_at + 4 + type_bytes + 4 + 8));
  };
  // The root's tile count: after the transform (a ScaleTranslateMap, six Vec3d),
  // the tree's buffer count and the background.
  const auto root_counts_at = [](const std::string& b) {
    return b.find("ScaleTranslateMap") + std::strlen("ScaleTranslateMap") + 6 * 24 + 4 + 12;
  };

  // A sparse vector grid: a first leaf of 64 equal active voxels (inactive ones
  // the background, so its buffer is its mask, a flag byte and one chunk), then
  // leaves whose inactive values take each of the value blocks' flags, an active
  // 8^3 tile and an inactive root tile. Values are exact in half floats.
  const openvdb::Vec3f bg(0.5f, -1.0f, 2.0f);
  const auto sparse = [&](bool half) {
    auto g = openvdb::Vec3SGrid::create(bg);
    g->setName("wind");
    auto xf = openvdb::math::Transform::createLinearTransform(0.5);
    xf->postTranslate(openvdb::Vec3d(1, 2, 3));
    g->setTransform(xf);
    g->setSaveFloatAsHalf(half);
    auto acc = g->getAccessor();
    for (int i = 0; i < 4; ++i)
      for (int j = 0; j < 4; ++j)
        for (int k = 0; k < 4; ++k) acc.setValueOn(openvdb::Coord(-64 + i, -64 + j, -64 + k), {1, 2, 3});
    // A leaf filled with inactive `off` (a tile until a voxel is set), voxel x0 active.
    const auto leaf = [&](int x0, const openvdb::Vec3f& off, const openvdb::Vec3f& on) {
      g->tree().fill(openvdb::CoordBBox(openvdb::Coord(x0, 0, 0), openvdb::Coord(x0 + 7, 7, 7)), off, false);
      acc.setValueOn(openvdb::Coord(x0, 0, 0), on);
    };
    acc.setValueOn(openvdb::Coord(-8, 0, 0), {1, 0, 1});  // inactive: the background and one other value
    acc.setValueOff(openvdb::Coord(-7, 0, 0), {7, 7, 7});
    acc.setValueOn(openvdb::Coord(0, 0, 0), {1, 1, 0});  // the background and -background
    acc.setValueOff(openvdb::Coord(1, 0, 0), -bg);
    leaf(8, {7, 7, 7}, {4, 5, 6});  // one value, not the background
    leaf(16, {2, 2, 2}, {1, 1, 1});  // two values, neither the background
    acc.setValueOff(openvdb::Coord(17, 0, 0), {3, 3, 3});
    leaf(24, -bg, {1, 0, 0});  // -background
    acc.setValueOn(openvdb::Coord(32, 1, 0), {0, 1, 0});  // many values
    for (int n = 0; n < 5; ++n) acc.setValueOff(openvdb::Coord(32 + n, 0, 0), openvdb::Vec3f(float(n)));
    g->tree().addTile(1, openvdb::Coord(40, 0, 0), {0.25f, 0.75f, -4}, /*active=*/true);
    g->tree().addTile(3, openvdb::Coord(8192, 0, 0), {9, 9, 9}, /*active=*/false);
    return g;
  };
  // The grid's active box, -64..47 x -64..7 x -64..7, as read_field_file reads it.
  const auto expect_sparse = [&](const std::string& name) {
    SCOPED_TRACE(name);
    std::unique_ptr<Field> f;
    ASSERT_NO_THROW(f = read(file(name)));
    const UniformGrid& u = as_uniform(f);
    EXPECT_EQ(u.dims().nx, 112);
    EXPECT_EQ(u.dims().ny, 72);
    EXPECT_EQ(u.dims().nz, 72);
    const auto at = [&](int x, int y, int z) { return node_of(*f, x + 64, y + 64, z + 64); };
    EXPECT_EQ(at(-61, -62, -63).y, 2);
    EXPECT_EQ(at(-8, 0, 0).z, 1);
    EXPECT_EQ(at(0, 0, 0).y, 1);
    EXPECT_EQ(at(8, 0, 0).z, 6);
    EXPECT_EQ(at(9, 0, 0).x, 0.5);  // inactive: the background
    EXPECT_EQ(at(16, 0, 0).x, 1);
    EXPECT_EQ(at(24, 0, 0).x, 1);
    EXPECT_EQ(at(25, 0, 0).y, -1);
    EXPECT_EQ(at(32, 1, 0).y, 1);
    EXPECT_EQ(at(44, 5, 6).z, -4);  // in the active tile
  };
  const auto write_sparse = [&](const std::string& name, std::uint32_t compression, bool half) {
    openvdb::io::File out(file(name));
    out.setCompression(compression);
    out.write(openvdb::GridPtrVec{sparse(half)});
    out.close();
    expect_sparse(name);
    return bytes_of(name);
  };
  namespace vio = openvdb::io;
  const std::string blosc = write_sparse("blosc.vdb", vio::COMPRESS_BLOSC | vio::COMPRESS_ACTIVE_MASK, false);
  const std::string zip = write_sparse("zip.vdb", vio::COMPRESS_ZIP | vio::COMPRESS_ACTIVE_MASK, false);
  write_sparse("none.vdb", vio::COMPRESS_NONE, false);
  write_sparse("mask.vdb", vio::COMPRESS_ACTIVE_MASK, false);
  write_sparse("zip_all.vdb", vio::COMPRESS_ZIP, false);
  const std::string half = write_sparse("half.vdb", vio::COMPRESS_BLOSC | vio::COMPRESS_ACTIVE_MASK, true);
  write_sparse("half_zip.vdb", vio::COMPRESS_ZIP | vio::COMPRESS_ACTIVE_MASK, true);
  write_sparse("half_none.vdb", vio::COMPRESS_NONE, true);
  {
    std::ofstream out(file("stream.vdb"), std::ios::binary);
    openvdb::io::Stream(out).write(openvdb::GridPtrVec{sparse(false)});
  }
  expect_sparse("stream.vdb");
  write_field_file(make_builtin_field("tornado", {{"res", "4"}}), file("t.vdb"));
  const std::string tornado = bytes_of("t.vdb");
  ASSERT_NO_THROW(read(file("t.vdb")));

  const auto bad = [&](const std::string& name, const std::string& bytes, std::size_t at,
                       std::initializer_list<std::string> problem) {
    SCOPED_TRACE(name);
    write(name, bytes);
    expect_input_error([&] { read(file(name)); }, {name, "byte " + std::to_string(at)});
    expect_input_error([&] { read(file(name)); }, problem);
  };
  // The tornado's one leaf: its buffer is its mask, a flag byte, then a blosc
  // chunk of 64 active vectors. A negative size is read into the node's buffer
  // before OpenVDB compares it with the buffer's size.
  const std::size_t t_chunk = buffers_at(tornado) + 64 + 1;
  bad("t_negative.vdb", set64(tornado, t_chunk, -100000), t_chunk,
      {"blosc chunk stored uncompressed holds 100000 bytes", "values take 768"});
  bad("t_past.vdb", set64(tornado, t_chunk, 1000000), t_chunk, {"blosc chunk of 1000000 bytes runs past the end"});
  const std::size_t t_counts = root_counts_at(tornado);
  bad("t_tiles.vdb", set32(tornado, t_counts, 0xFFFFFFFFu), t_counts, {"4294967295 tiles", "cannot fit"});
  bad("t_children.vdb", set32(tornado, t_counts + 4, 1000), t_counts + 4, {"1000 children", "cannot fit"});
  // Every bit of the 32^3 node's child mask (after the root's counts and its
  // child's origin).
  std::string all = tornado;
  all.replace(t_counts + 8 + 12, 4096, std::string(4096, '\xff'));
  bad("t_mask.vdb", all, t_counts + 8 + 12, {"child mask holds 32768 children"});

  // The sparse grid's first leaf, blosc and zip; its root holds one tile.
  const std::size_t chunk = buffers_at(blosc) + 64 + 1;
  ASSERT_GT(get64(blosc, chunk), 16);  // compressed
  bad("b_negative.vdb", set64(blosc, chunk, -769), chunk, {"blosc chunk stored uncompressed holds 769", "take 768"});
  bad("b_past.vdb", set64(blosc, chunk, std::int64_t(blosc.size())), chunk, {"runs past the end of its grid"});
  // Blosc trusts its header's compressed size as the length of its input.
  bad("b_header.vdb", set32(blosc, chunk + 8 + 12, std::uint32_t(get64(blosc, chunk) + 1)), chunk + 8 + 12,
      {"header claims", "compressed bytes"});
  std::string flipped = blosc;
  flipped[buffers_at(blosc)] ^= 1;
  bad("b_leaf_mask.vdb", flipped, buffers_at(blosc), {"value mask differs"});
  const std::size_t counts = root_counts_at(blosc);
  bad("b_tiles.vdb", set32(blosc, counts, 0xFFFFFFFFu), counts, {"4294967295 tiles of 25 bytes"});
  bad("b_children.vdb", set32(blosc, counts + 4, 70000), counts + 4, {"70000 children"});
  const std::size_t zchunk = buffers_at(zip) + 64 + 1;
  bad("z_negative.vdb", set64(zip, zchunk, -100000), zchunk,
      {"zip chunk stored uncompressed holds 100000", "take 768"});
  bad("z_past.vdb", set64(zip, zchunk, 1 << 30), zchunk, {"zip chunk of 1073741824 bytes runs past"});
  // Half floats: 64 vectors take 384 bytes, not 768.
  const std::size_t hchunk = buffers_at(half) + 64 + 1;
  bad("h_negative.vdb", set64(half, hchunk, -768), hchunk, {"holds 768 bytes", "take 384"});
  // A stream (no grid offsets): the grid follows its descriptor.
  const std::string stream = bytes_of("stream.vdb");
  const std::size_t s_counts = root_counts_at(stream);
  bad("s_tiles.vdb", set32(stream, s_counts, 0xFFFFFFFFu), s_counts, {"4294967295 tiles"});

  // OpenVDB reads a typed metadata value by its type's size, whatever the file says.
  const std::size_t voxels = tornado.find("file_voxel_count") + std::strlen("file_voxel_count") + 4 + 5;
  bad("t_meta.vdb", set32(tornado, voxels, 9), voxels, {"'int64' holds 9 bytes, not 8"});
  // A newline in a grid type name (OpenVDB's message would quote it raw).
  std::string type = tornado;
  type[type.find(vec3_type) + 2] = '\n';
  bad("t_type.vdb", type, tornado.find(vec3_type) - 4, {"unknown grid type 'Tr?e_vec3s_5_4_3'"});
}

TEST_F(FieldIo, MissingAndUnknownFiles) {
  expect_input_error([&] { read(file("none.vti")); }, {"none.vti", "no such file"});
  expect_input_error([&] { read(write("junk.vdb", "definitely not openvdb")); }, {"junk.vdb", "OpenVDB"});
  expect_input_error([&] { read(write("junk.bin", "#!/bin/sh\n")); }, {"junk.bin", "unknown field file format"});
  expect_input_error([&] { load_field(parse_field_spec(file("none.vtk"))); }, {"none.vtk", "no such file"});
}

}  // namespace
}  // namespace flowscene

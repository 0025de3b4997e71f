// PLOT3D grid and Q files: write->read round trips through every variant with the
// variant detected from the bytes, the real files in ../shared/data, and an
// InputError naming the right place (byte N, value N) for each kind of damage.
#include "io/plot3d.h"

#include "util/errors.h"

#include "expect_error.h"
#include "temp_dir_test.h"

#include <gtest/gtest.h>

#include <unistd.h>

#include <algorithm>
#include <bit>
#include <cstdint>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <functional>
#include <map>
#include <optional>
#include <sstream>

namespace flowscene {
namespace {

namespace fs = std::filesystem;
using io::Plot3DBlock;
using io::Plot3DData;
using io::Plot3DFormat;
using io::Plot3DOverrides;

// ---- helpers ---------------------------------------------------------------------

class Plot3D : public testing::TempDirTest {};

std::string read_bytes(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  return std::string((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
}

// Real data: $FLOWSCENE_SHARED_DATA when set, else ../shared/data beside the
// source tree (the folder test_field_io.cpp reads).
std::string shared_data(const std::string& relative) {
  if (const char* dir = std::getenv("FLOWSCENE_SHARED_DATA"); dir && *dir) return std::string(dir) + "/" + relative;
#ifdef FLOWSCENE_SHARED_DATA_DIR
  return std::string(FLOWSCENE_SHARED_DATA_DIR) + "/" + relative;
#else
  return "../shared/data/" + relative;
#endif
}

using testing::expect_input_error;
using testing::expect_usage_error;

// Binary scalars in a chosen byte order.
template <typename T>
void put(std::string& out, T v, bool big_endian) {
  char b[sizeof(T)];
  std::memcpy(b, &v, sizeof(T));
  if (big_endian != (std::endian::native == std::endian::big)) std::reverse(b, b + sizeof(T));
  out.append(b, sizeof(T));
}

std::string name_of(const Plot3DFormat& f) {
  std::ostringstream s;
  s << (f.ascii ? "ascii" : "binary") << (f.big_endian ? " big" : " little") << (f.records ? " records" : " no-records")
    << (f.multi_block ? " multi" : " single") << (f.three_d ? " 3D" : " 2D") << (f.double_precision ? " double" : " float")
    << (f.iblank ? " iblank" : " no-iblank");
  return s.str();
}

Plot3DFormat make_format(bool ascii, bool big, bool records, bool multi, bool three_d, bool dbl, bool iblank) {
  Plot3DFormat f;
  f.ascii = ascii;
  f.big_endian = big;
  f.records = records;
  f.multi_block = multi;
  f.three_d = three_d;
  f.double_precision = dbl;
  f.iblank = iblank;
  return f;
}

// Every part fixed, as the user would with options.
Plot3DOverrides fixed(const Plot3DFormat& f) {
  Plot3DOverrides o;
  o.ascii = f.ascii;
  if (!f.ascii) {
    o.big_endian = f.big_endian;
    o.records = f.records;
  }
  o.multi_block = f.multi_block;
  o.three_d = f.three_d;
  o.double_precision = f.double_precision;
  o.iblank = f.iblank;
  return o;
}

// Block b of the sample: coordinates and solution that are not binary fractions
// (so float and double differ) and not all whole (so ASCII tokens vary);
// IBLANK -1, 0, 1 in turn. A 2D block has z = 0 and q[3] = 0, as read back.
Plot3DBlock sample_block(int b, int ni, int nj, int nk, bool three_d, bool iblank) {
  Plot3DBlock k;
  k.ni = ni;
  k.nj = nj;
  k.nk = nk;
  k.has_q = true;
  k.mach = 0.3 + 0.1 * b;
  k.alpha = 2.5 - b;
  k.reynolds = 1.5e6 + b;
  k.time = 0.125 * (b + 1);
  for (int kk = 0; kk < nk; ++kk)
    for (int j = 0; j < nj; ++j)
      for (int i = 0; i < ni; ++i) {
        const int n = i + ni * (j + nj * kk);
        k.x.push_back(1.1 * i + 0.3 * j - 0.07 * kk + b);
        k.y.push_back(0.9 * j - 0.2 * i + 0.013 * kk * kk);
        k.z.push_back(three_d ? 0.7 * kk + 0.05 * i * j - b : 0.0);
        if (iblank) k.iblank.push_back(n % 3 - 1);
        for (int v = 0; v < 5; ++v) k.q[v].push_back(v == 3 && !three_d ? 0.0 : (v + 1) * 0.7 + 0.013 * n - 0.2 * b);
      }
  return k;
}

// Two blocks of odd sizes (multi) or the first (single).
Plot3DData sample(bool multi, bool three_d, bool iblank) {
  Plot3DData d;
  d.blocks.push_back(sample_block(0, 3, 4, three_d ? 5 : 1, three_d, iblank));
  if (multi) d.blocks.push_back(sample_block(1, 2, 3, three_d ? 2 : 1, three_d, iblank));
  return d;
}

// What a file of the given precision holds of v.
double stored(double v, bool dbl) { return dbl ? v : double(float(v)); }

::testing::AssertionResult same_values(const std::vector<double>& got, const std::vector<double>& want, bool dbl) {
  if (got.size() != want.size())
    return ::testing::AssertionFailure() << got.size() << " values, expected " << want.size();
  for (std::size_t i = 0; i < got.size(); ++i)
    if (got[i] != stored(want[i], dbl))  // exact: double bit for bit, float rounded once
      return ::testing::AssertionFailure() << "[" << i << "] = " << got[i] << ", expected " << stored(want[i], dbl);
  return ::testing::AssertionSuccess();
}

void expect_same_format(const Plot3DFormat& got, const Plot3DFormat& want) {
  EXPECT_EQ(name_of(got), name_of(want));
}

void expect_blocks_match(const Plot3DData& got, const Plot3DData& want, const Plot3DFormat& f) {
  ASSERT_EQ(got.blocks.size(), want.blocks.size());
  for (std::size_t b = 0; b < got.blocks.size(); ++b) {
    SCOPED_TRACE("block " + std::to_string(b + 1));
    const Plot3DBlock& g = got.blocks[b];
    const Plot3DBlock& w = want.blocks[b];
    EXPECT_EQ(g.ni, w.ni);
    EXPECT_EQ(g.nj, w.nj);
    EXPECT_EQ(g.nk, w.nk);
    EXPECT_TRUE(same_values(g.x, w.x, f.double_precision));
    EXPECT_TRUE(same_values(g.y, w.y, f.double_precision));
    EXPECT_TRUE(same_values(g.z, w.z, f.double_precision));
    if (f.iblank) EXPECT_EQ(g.iblank, w.iblank);
    else EXPECT_TRUE(g.iblank.empty());
    EXPECT_TRUE(g.has_q);
    EXPECT_EQ(g.mach, stored(w.mach, f.double_precision));
    EXPECT_EQ(g.alpha, stored(w.alpha, f.double_precision));
    EXPECT_EQ(g.reynolds, stored(w.reynolds, f.double_precision));
    EXPECT_EQ(g.time, stored(w.time, f.double_precision));
    for (int v = 0; v < 5; ++v) EXPECT_TRUE(same_values(g.q[v], w.q[v], f.double_precision)) << "q[" << v << "]";
  }
}

std::pair<double, double> range_of(const std::vector<double>& v) {
  const auto [lo, hi] = std::minmax_element(v.begin(), v.end());
  return {*lo, *hi};
}

// ---- round trips ------------------------------------------------------------------

// Every variant: 16 ASCII (ASCII has no byte order or record markers) and 64
// binary. With these sizes (3x4x5 and 2x3x2, or 3x4 and 2x3) no other variant fits
// any of the files, so detection without overrides must find the one written;
// reading with every part fixed must give the same.
TEST_F(Plot3D, EveryVariantRoundTripsAndIsDetected) {
  int variants = 0;
  for (bool ascii : {false, true})
    for (bool big : {false, true})
      for (bool records : {false, true}) {
        if (ascii && (big || records)) continue;
        for (bool multi : {false, true})
          for (bool three_d : {false, true})
            for (bool dbl : {false, true})
              for (bool iblank : {false, true}) {
                const Plot3DFormat f = make_format(ascii, big, records, multi, three_d, dbl, iblank);
                SCOPED_TRACE(name_of(f));
                const Plot3DData data = sample(multi, three_d, iblank);
                const std::string g = file("grid" + std::to_string(variants) + ".xyz");
                const std::string q = file("grid" + std::to_string(variants) + ".q");
                ++variants;
                ASSERT_NO_THROW(io::write_plot3d(data, g, q, f));
                EXPECT_TRUE(io::looks_like_plot3d_grid(g));

                Plot3DData back;
                ASSERT_NO_THROW(back = io::read_plot3d(g, q, {}));
                expect_same_format(back.grid_format, f);
                Plot3DFormat qf = f;
                qf.iblank = false;  // Q files have none
                expect_same_format(back.q_format, qf);
                expect_blocks_match(back, data, f);

                Plot3DData forced;
                ASSERT_NO_THROW(forced = io::read_plot3d(g, q, fixed(f)));
                expect_same_format(forced.grid_format, f);
                expect_blocks_match(forced, data, f);

                // The grid alone.
                Plot3DData grid_only;
                ASSERT_NO_THROW(grid_only = io::read_plot3d(g, "", {}));
                expect_same_format(grid_only.grid_format, f);
                ASSERT_EQ(grid_only.blocks.size(), data.blocks.size());
                EXPECT_FALSE(grid_only.blocks[0].has_q);
                EXPECT_TRUE(same_values(grid_only.blocks[0].x, data.blocks[0].x, dbl));
              }
      }
  EXPECT_EQ(variants, 80);
}

TEST_F(Plot3D, AsciiReadsFortranDoubleExponents) {
  const std::string g = write("d.xyz", "2 1 1\n0.5D0 1.5d+00\n0 0\n0 0\n");
  const Plot3DData d = io::read_plot3d(g, "", {});
  expect_same_format(d.grid_format, make_format(true, false, false, false, true, false, false));
  ASSERT_EQ(d.blocks.size(), 1u);
  EXPECT_EQ(d.blocks[0].x, (std::vector<double>{0.5, 1.5}));
  EXPECT_EQ(d.blocks[0].z, (std::vector<double>{0, 0}));
}

TEST_F(Plot3D, WriterRefusesWhatTheFormatCannotHold) {
  const std::string g = file("w.xyz"), q = file("w.q");
  expect_usage_error([&] { io::write_plot3d(sample(true, true, false), g, q, make_format(false, false, true, false, true, false, false)); },
                     {"w.xyz", "cannot hold 2 blocks"});
  expect_usage_error([&] { io::write_plot3d(sample(false, true, false), g, q, make_format(false, false, true, false, false, false, false)); },
                     {"w.xyz", "block 1 is 3D (nk = 5)"});
  Plot3DData short_x = sample(false, true, false);
  short_x.blocks[0].x.pop_back();
  expect_usage_error([&] { io::write_plot3d(short_x, g, q, Plot3DFormat{}); }, {"block 1's x has 59 values", "60"});
  Plot3DData half_q = sample(true, true, false);
  half_q.blocks[1].has_q = false;
  expect_usage_error([&] { io::write_plot3d(half_q, g, q, make_format(false, false, true, true, true, false, false)); },
                     {"w.q", "block 2 has no solution"});
  EXPECT_FALSE(fs::exists(g));  // nothing written
  EXPECT_FALSE(fs::exists(q));
}

// ---- real files --------------------------------------------------------------------
// They live in ../shared/data beside the project; without it these tests skip.
// Expected numbers were read from the files with Python's struct module; the files
// hold float32, which widens to double exactly, so the comparisons are exact.

TEST_F(Plot3D, CombustorBigEndianSingleBlock) {
  const std::string xyz = shared_data("vtkdata/combxyz.bin"), q = shared_data("vtkdata/combq.bin");
  if (!fs::exists(xyz) || !fs::exists(q)) GTEST_SKIP() << "shared data not present: " << xyz;
  EXPECT_TRUE(io::looks_like_plot3d_grid(xyz));
  const Plot3DData d = io::read_plot3d(xyz, q, {});
  expect_same_format(d.grid_format, make_format(false, true, false, false, true, false, false));
  expect_same_format(d.q_format, make_format(false, true, false, false, true, false, false));
  ASSERT_EQ(d.blocks.size(), 1u);
  const Plot3DBlock& b = d.blocks[0];
  EXPECT_EQ(b.ni, 57);
  EXPECT_EQ(b.nj, 33);
  EXPECT_EQ(b.nk, 25);
  ASSERT_EQ(b.x.size(), 47025u);
  EXPECT_TRUE(b.iblank.empty());
  EXPECT_EQ(range_of(b.x), std::make_pair(0.0, 16.510000228881836));
  EXPECT_EQ(range_of(b.y), std::make_pair(-5.662140846252441, 5.662140846252441));
  EXPECT_EQ(range_of(b.z), std::make_pair(23.33116912841797, 36.19499969482422));
  EXPECT_EQ(b.x[0], 2.6670000553131104);
  EXPECT_EQ(b.y[0], -3.7747600078582764);
  EXPECT_EQ(b.z[0], 23.83292007446289);
  EXPECT_EQ(b.x[12345], 10.367050170898438);
  EXPECT_EQ(b.y[12345], 0.5911391973495483);
  EXPECT_EQ(b.z[12345], 30.372879028320312);
  EXPECT_EQ(b.z[47024], 35.7493782043457);

  ASSERT_TRUE(b.has_q);
  EXPECT_EQ(b.mach, 0.0);  // this file's free-stream header is all zeros
  EXPECT_EQ(b.alpha, 0.0);
  EXPECT_EQ(b.reynolds, 0.0);
  EXPECT_EQ(b.time, 0.0);
  EXPECT_EQ(range_of(b.q[0]), std::make_pair(0.19781309366226196, 0.710419237613678));
  EXPECT_EQ(range_of(b.q[1]), std::make_pair(-368.5411682128906, 368.3779602050781));
  EXPECT_EQ(range_of(b.q[2]), std::make_pair(-392.2895812988281, 380.3102111816406));
  EXPECT_EQ(range_of(b.q[3]), std::make_pair(-287.27032470703125, 297.8510437011719));
  EXPECT_EQ(range_of(b.q[4]), std::make_pair(0.0, 0.0));  // its energy array is all zeros too
  EXPECT_EQ(b.q[0][0], 0.49898266792297363);
  EXPECT_EQ(b.q[0][12345], 0.288654088973999);
  EXPECT_EQ(b.q[1][12345], 160.97166442871094);
  EXPECT_EQ(b.q[2][12345], 173.1585235595703);
  EXPECT_EQ(b.q[3][12345], 29.08719825744629);
  EXPECT_EQ(b.q[0][47024], 0.34132641553878784);

  // The wrong byte order, forced, cannot fit.
  Plot3DOverrides little;
  little.big_endian = false;
  expect_input_error([&] { io::read_plot3d(xyz, q, little); }, {"combxyz.bin", "little-endian"});
}

TEST_F(Plot3D, MayaviTinyMultiBlockFortranRecords) {
  const std::string xyz = shared_data("mayavi/tiny.xyz"), q = shared_data("mayavi/tiny.q");
  if (!fs::exists(xyz) || !fs::exists(q)) GTEST_SKIP() << "shared data not present: " << xyz;
  EXPECT_TRUE(io::looks_like_plot3d_grid(xyz));
  const Plot3DData d = io::read_plot3d(xyz, q, {});
  expect_same_format(d.grid_format, make_format(false, false, true, true, true, false, false));
  expect_same_format(d.q_format, make_format(false, false, true, true, true, false, false));
  ASSERT_EQ(d.blocks.size(), 5u);
  for (std::size_t n = 0; n < 5; ++n) {
    SCOPED_TRACE("block " + std::to_string(n + 1));
    const Plot3DBlock& b = d.blocks[n];
    EXPECT_EQ(b.ni, 2);
    EXPECT_EQ(b.nj, 2);
    EXPECT_EQ(b.nk, 2);
    ASSERT_EQ(b.x.size(), 8u);
    // Unit cubes side by side along x: block n spans x in [n+1, n+2], y and z in [1, 2].
    for (int k = 0; k < 2; ++k)
      for (int j = 0; j < 2; ++j)
        for (int i = 0; i < 2; ++i) {
          const std::size_t p = std::size_t(i + 2 * j + 4 * k);
          EXPECT_EQ(b.x[p], double(n + 1) + i);
          EXPECT_EQ(b.y[p], 1.0 + j);
          EXPECT_EQ(b.z[p], 1.0 + k);
        }
    ASSERT_TRUE(b.has_q);
    EXPECT_EQ(b.mach, 0.5);
    EXPECT_EQ(b.alpha, 0.0);
    EXPECT_EQ(b.reynolds, 100000.0);
    EXPECT_EQ(b.time, 0.0);
    // Uniform state: the same five float32 values at every node.
    const double expected[5] = {double(0.9f), double(1.17f), double(1.08f), double(0.99f), double(7.703f)};
    for (int v = 0; v < 5; ++v) EXPECT_EQ(range_of(b.q[v]), std::make_pair(expected[v], expected[v])) << "q[" << v << "]";
  }
}

// ---- malformed files -----------------------------------------------------------------

TEST_F(Plot3D, TruncatedGridNamesTheMissingBytes) {
  // Only the header of a 57x33x25 big-endian grid: every other variant fails
  // sooner, so the message is about the most plausible one.
  std::string header;
  for (int n : {57, 33, 25}) put<std::int32_t>(header, n, true);
  const std::string g = write("grid.bin", header);
  expect_input_error([&] { io::read_plot3d(g, "", {}); },
                     {"grid.bin:byte 12: file ends at byte 12 but block 1's coordinates need 564300 bytes more "
                      "(3D, single precision, big-endian, no record markers"});

  // Cut inside the coordinates: a 2D reading of the same bytes (dims 3x4, then 8
  // bytes left over) must not win over the 3D reading whose header is longer.
  const Plot3DFormat f = make_format(false, true, false, false, true, false, false);
  const std::string whole = file("whole.xyz");
  io::write_plot3d(sample(false, true, false), whole, "", f);
  const std::string cut = write("cut.xyz", read_bytes(whole).substr(0, 112));
  expect_input_error([&] { io::read_plot3d(cut, "", {}); },
                     {"cut.xyz:byte 12: file ends at byte 112 but block 1's coordinates need 620 bytes more", "3D"});
}

TEST_F(Plot3D, BadRecordMarkerNamesItsByte) {
  // Little-endian, markers, 3D float 3x4x5: [0] 12, [4] dims, [16] 12, [20] 720,
  // [24] 720 bytes of coordinates, [744] 720.
  const std::string whole = file("whole.xyz");
  io::write_plot3d(sample(false, true, false), whole, "", make_format(false, false, true, false, true, false, false));
  std::string bytes = read_bytes(whole);
  ASSERT_EQ(bytes.size(), 748u);

  std::string after = bytes;
  std::string marker;
  put<std::int32_t>(marker, 721, false);
  after.replace(744, 4, marker);
  const std::string g1 = write("after.xyz", after);
  expect_input_error([&] { io::read_plot3d(g1, "", {}); },
                     {"after.xyz:byte 744", "the record marker after block 1's coordinates says 721 bytes, expected 720"});

  std::string before = bytes;
  marker.clear();
  put<std::int32_t>(marker, 700, false);
  before.replace(20, 4, marker);
  const std::string g2 = write("before.xyz", before);
  expect_input_error([&] { io::read_plot3d(g2, "", {}); },
                     {"before.xyz:byte 20", "the record marker before block 1's coordinates says 700 bytes, expected 720"});
}

TEST_F(Plot3D, QFileMustMatchTheGrid) {
  const Plot3DFormat single = make_format(false, false, true, false, true, false, false);
  const std::string g = file("a.xyz"), q = file("a.q"), g6 = file("b.xyz"), q6 = file("b.q");
  io::write_plot3d(sample(false, true, false), g, q, single);
  Plot3DData nk6;
  nk6.blocks.push_back(sample_block(0, 3, 4, 6, true, false));
  io::write_plot3d(nk6, g6, q6, single);
  // Q header: [0] marker, [4] ni, [8] nj, [12] nk.
  expect_input_error([&] { io::read_plot3d(g, q6, {}); },
                     {"b.q:byte 12", "block 1's nk is 6 in the Q file but 5 in the grid"});

  const Plot3DFormat multi = make_format(false, false, true, true, true, false, false);
  const std::string gm = file("m.xyz"), qm = file("m.q"), g1 = file("one.xyz"), q1 = file("one.q");
  io::write_plot3d(sample(true, true, false), gm, qm, multi);
  io::write_plot3d(sample(false, true, false), g1, q1, multi);
  // [0] marker, [4] the block count.
  expect_input_error([&] { io::read_plot3d(gm, q1, {}); }, {"one.q:byte 4", "the Q file has 1 block but the grid has 2"});
}

TEST_F(Plot3D, NegativeDimension) {
  std::string bytes;
  for (int n : {3, -4, 5}) put<std::int32_t>(bytes, n, true);
  bytes += std::string(720, '\0');
  const std::string g = write("neg.xyz", bytes);
  expect_input_error([&] { io::read_plot3d(g, "", {}); }, {"neg.xyz:byte 4", "block 1's nj is -4", "big-endian"});
}

TEST_F(Plot3D, TrailingBytesAreAnError) {
  const std::string whole = file("whole.xyz");
  io::write_plot3d(sample(false, true, false), whole, "", make_format(false, true, false, false, true, false, false));
  const std::string g = write("trail.xyz", read_bytes(whole) + "garbage");  // 12 + 720 bytes, then 7
  expect_input_error([&] { io::read_plot3d(g, "", {}); },
                     {"trail.xyz:byte 732", "7 bytes follow the last block (the file should end at byte 732)"});
}

TEST_F(Plot3D, AsciiPlacesAreValueNumbers) {
  const std::string whole = file("whole.xyz");
  io::write_plot3d(sample(false, true, false), whole, "", make_format(true, false, false, false, true, false, false));
  std::istringstream in(read_bytes(whole));
  std::vector<std::string> tokens;
  for (std::string t; in >> t;) tokens.push_back(t);
  ASSERT_EQ(tokens.size(), 3u + 180u);
  tokens[16] = "abc";  // value 17: the 14th x coordinate
  std::string text;
  for (const auto& t : tokens) text += t + " ";
  const std::string g = write("bad.xyz", text);
  expect_input_error([&] { io::read_plot3d(g, "", {}); },
                     {"bad.xyz:value 17", "expected a number in block 1's coordinates, found 'abc'", "ASCII"});

  // Dimensions must be whole numbers.
  std::string fractional = "3.5 4 5\n";
  for (int i = 0; i < 180; ++i) fractional += "0 ";
  const std::string g2 = write("frac.xyz", fractional);
  expect_input_error([&] { io::read_plot3d(g2, "", {}); },
                     {"frac.xyz:value 1", "block 1's ni: expected a whole number, found '3.5'"});
}

// ---- options and overrides ------------------------------------------------------------

TEST_F(Plot3D, ParseOptions) {
  const Plot3DOverrides o = io::parse_plot3d_options({{"q", "flow.q"},
                                                      {"format", "binary"},
                                                      {"endian", "big"},
                                                      {"records", "none"},
                                                      {"blocks", "multi"},
                                                      {"dims", "2"},
                                                      {"precision", "double"},
                                                      {"iblank", "yes"}});
  const auto is = [](const std::optional<bool>& v, bool want) { return v.has_value() && *v == want; };
  EXPECT_TRUE(is(o.ascii, false));
  EXPECT_TRUE(is(o.big_endian, true));
  EXPECT_TRUE(is(o.records, false));
  EXPECT_TRUE(is(o.multi_block, true));
  EXPECT_TRUE(is(o.three_d, false));
  EXPECT_TRUE(is(o.double_precision, true));
  EXPECT_TRUE(is(o.iblank, true));
  const Plot3DOverrides none = io::parse_plot3d_options({});
  EXPECT_FALSE(none.ascii || none.big_endian || none.records || none.multi_block || none.three_d ||
               none.double_precision || none.iblank);

  expect_usage_error([] { io::parse_plot3d_options({{"bogus", "1"}}); },
                     {"'bogus'", "q, format, endian, records, blocks, dims, precision, iblank"});
  expect_usage_error([] { io::parse_plot3d_options({{"endian", "middle"}}); }, {"endian=middle", "big", "little"});
  expect_usage_error([] { io::parse_plot3d_options({{"dims", "4"}}); }, {"dims=4", "dims=3", "dims=2"});
}

TEST_F(Plot3D, OverridesThatContradictTheFile) {
  const std::string g = file("le.xyz"), q = file("le.q");
  io::write_plot3d(sample(true, true, false), g, q, make_format(false, false, true, true, true, false, false));
  Plot3DOverrides big;
  big.big_endian = true;
  expect_input_error([&] { io::read_plot3d(g, q, big); }, {"le.xyz", "big-endian"});
  Plot3DOverrides dbl;
  dbl.double_precision = true;
  expect_input_error([&] { io::read_plot3d(g, q, dbl); }, {"le.xyz", "double precision"});
  Plot3DOverrides ascii_records;
  ascii_records.ascii = true;
  ascii_records.records = true;
  expect_usage_error([&] { io::read_plot3d(g, q, ascii_records); }, {"records=fortran", "format=ascii"});
}

TEST_F(Plot3D, SnifferRejectsOtherFiles) {
  EXPECT_FALSE(io::looks_like_plot3d_grid(write("text.txt", "hello world\n")));
  EXPECT_FALSE(io::looks_like_plot3d_grid(write("noise.bin", std::string(64, '\xAB'))));
  EXPECT_FALSE(io::looks_like_plot3d_grid(write("empty.bin", "")));
  EXPECT_FALSE(io::looks_like_plot3d_grid(file("missing.xyz")));
  expect_input_error([&] { io::read_plot3d(file("empty.bin"), "", {}); }, {"empty.bin", "empty"});
}

}  // namespace
}  // namespace flowscene

// read_grids_in_parallel (io/vdb_file.h) reads grids through streams of its own:
// every grid it reads must equal what OpenVDB's own io::File reads from the same
// file, for both of OpenVDB's layouts (a file with grid offsets, a stream without),
// half floats, instanced grids and reads larger than its buffer; damaged files get
// one message naming the file.
#include "expect_error.h"
#include "io/vdb_file.h"

#include <gtest/gtest.h>
#include <openvdb/io/Stream.h>
#include <openvdb/openvdb.h>

#include <filesystem>
#include <fstream>
#include <random>
#include <string>

namespace flowscene {
namespace {

using testing::expect_input_error;

class VdbFile : public ::testing::Test {
 protected:
  void SetUp() override {
    openvdb::initialize();
    dir_ = std::filesystem::temp_directory_path() / ("flowscene_vdb_file_" + std::to_string(::getpid()));
    std::filesystem::create_directories(dir_);
  }
  void TearDown() override { std::filesystem::remove_all(dir_); }
  std::string file(const std::string& name) const { return (dir_ / name).string(); }
  std::filesystem::path dir_;
};

// 300,000 random voxels over 4,096 leaves (so a grid is larger than one read
// buffer), an active tile and some inactive values.
openvdb::FloatGrid::Ptr random_float_grid(const std::string& name, unsigned seed) {
  auto grid = openvdb::FloatGrid::create(-1.0f);
  grid->setName(name);
  grid->setTransform(openvdb::math::Transform::createLinearTransform(0.25));
  auto acc = grid->getAccessor();
  std::mt19937 rng(seed);
  std::uniform_int_distribution<int> at(-64, 63);
  std::uniform_real_distribution<float> value(-1e3f, 1e3f);
  for (int n = 0; n < 300000; ++n) acc.setValue(openvdb::Coord(at(rng), at(rng), at(rng)), value(rng));
  for (int n = 0; n < 1000; ++n) acc.setValueOff(openvdb::Coord(at(rng), at(rng), at(rng)), value(rng));
  grid->tree().addTile(1, openvdb::Coord(512, 512, 512), 7.5f, /*active=*/true);
  return grid;
}

openvdb::Vec3SGrid::Ptr random_vector_grid(const std::string& name) {
  auto grid = openvdb::Vec3SGrid::create(openvdb::Vec3s(0.0f));
  grid->setName(name);
  auto acc = grid->getAccessor();
  std::mt19937 rng(7);
  std::uniform_int_distribution<int> at(-60, 60);
  std::uniform_real_distribution<float> value(-1, 1);
  for (int n = 0; n < 50000; ++n) acc.setValue(openvdb::Coord(at(rng), at(rng), at(rng)), {value(rng), value(rng), value(rng)});
  return grid;
}

// Same topology, same values (active and inactive), same transform and name.
template <typename GridT>
void expect_same_grid(const openvdb::GridBase::Ptr& got_base, const openvdb::GridBase::Ptr& want_base) {
  ASSERT_TRUE(got_base && want_base);
  auto got = openvdb::gridPtrCast<GridT>(got_base), want = openvdb::gridPtrCast<GridT>(want_base);
  ASSERT_TRUE(got && want) << "grid type";
  EXPECT_EQ(got->getName(), want->getName());
  EXPECT_EQ(got->transform(), want->transform());
  EXPECT_EQ(got->background(), want->background());
  EXPECT_TRUE(got->tree().hasSameTopology(want->tree()));
  EXPECT_EQ(got->tree().leafCount(), want->tree().leafCount());
  EXPECT_EQ(got->activeVoxelCount(), want->activeVoxelCount());
  std::size_t differ = 0, seen = 0;
  auto acc = got->getConstAccessor();
  for (auto it = want->cbeginValueAll(); it; ++it, ++seen)
    if (!(acc.getValue(it.getCoord()) == *it) || acc.isValueOn(it.getCoord()) != it.isValueOn()) ++differ;
  EXPECT_EQ(differ, 0u) << "of " << seen << " values";
}

openvdb::GridBase::Ptr read_with_openvdb(const std::string& path, const std::string& name) {
  openvdb::io::File f(path);
  f.open(/*delayLoad=*/false);
  openvdb::GridBase::Ptr g = f.readGrid(name);
  f.close();
  return g;
}

TEST_F(VdbFile, ReadsWhatOpenVdbReadsInAnyOrder) {
  auto a = random_float_grid("a", 1), h = random_float_grid("h", 2);
  h->setSaveFloatAsHalf(true);  // stored as half floats: both readers must widen them alike
  auto v = random_vector_grid("v");
  // A 3 MB metadata string: one read larger than the stream's buffer.
  a->insertMeta("note", openvdb::StringMetadata(std::string(3 << 20, 'x')));
  const std::string path = file("three.vdb");
  openvdb::io::File(path).write({a, h, v});
  ASSERT_GT(std::filesystem::file_size(path), std::uintmax_t(6) << 20);

  const auto grids = read_grids_in_parallel(path, {"v", "", "a", "h"});
  ASSERT_EQ(grids.size(), 4u);
  EXPECT_FALSE(grids[1]);
  expect_same_grid<openvdb::Vec3SGrid>(grids[0], read_with_openvdb(path, "v"));
  expect_same_grid<openvdb::FloatGrid>(grids[2], read_with_openvdb(path, "a"));
  expect_same_grid<openvdb::FloatGrid>(grids[3], read_with_openvdb(path, "h"));
  EXPECT_EQ(grids[2]->metaValue<std::string>("note"), std::string(std::size_t(3) << 20, 'x'));
  // Half floats really were written: values read back differ from the float originals.
  const std::size_t rounded = [&] {
    std::size_t n = 0;
    auto acc = openvdb::gridPtrCast<openvdb::FloatGrid>(grids[3])->getConstAccessor();
    for (auto it = h->cbeginValueOn(); it; ++it) n += acc.getValue(it.getCoord()) != *it;
    return n;
  }();
  EXPECT_GT(rounded, 0u);
}

TEST_F(VdbFile, ReadsAStreamWithoutGridOffsets) {
  auto a = random_float_grid("a", 3), b = random_float_grid("b", 4);
  openvdb::GridBase::Ptr twin = a->copyGrid();  // shares a's tree: written as an instance
  twin->setName("twin");
  const std::string path = file("stream.vdb");
  {
    std::ofstream out(path, std::ios::binary);
    openvdb::io::Stream(out).write({a, b, twin});
  }
  const auto grids = read_grids_in_parallel(path, {"b", "a", "twin"});
  expect_same_grid<openvdb::FloatGrid>(grids[0], b);
  expect_same_grid<openvdb::FloatGrid>(grids[1], a);
  expect_same_grid<openvdb::FloatGrid>(grids[2], twin);  // connected to a's tree, not left empty
  expect_input_error([&] { read_grids_in_parallel(path, {"a", "c"}); }, {"stream.vdb", "grid 'c'", "no such grid"});
}

TEST_F(VdbFile, ReadsAnInstancedGrid) {
  auto a = random_float_grid("a", 5);
  openvdb::GridBase::Ptr twin = a->copyGrid();  // shares a's tree: written once, as an instance
  twin->setName("twin");
  const std::string path = file("instanced.vdb");
  openvdb::io::File(path).write({a, twin});
  const auto grids = read_grids_in_parallel(path, {"twin"});
  expect_same_grid<openvdb::FloatGrid>(grids[0], read_with_openvdb(path, "twin"));
  EXPECT_EQ(grids[0]->activeVoxelCount(), a->activeVoxelCount());
}

TEST_F(VdbFile, DamagedFilesNameTheFile) {
  const std::string path = file("good.vdb");
  openvdb::io::File(path).write({random_float_grid("a", 6), random_float_grid("b", 7)});
  std::ifstream in(path, std::ios::binary);
  const std::string bytes((std::istreambuf_iterator<char>(in)), {});
  auto write = [&](const std::string& name, const std::string& content) {
    std::ofstream(file(name), std::ios::binary) << content;
    return file(name);
  };
  expect_input_error([&] { read_grids_in_parallel(path, {"a", "nope"}); }, {"good.vdb", "grid 'nope'", "no such grid"});
  // Cut inside the second grid's leaves: the layout check names where.
  expect_input_error([&] { read_grids_in_parallel(write("cut.vdb", bytes.substr(0, bytes.size() * 3 / 4)), {"a"}); },
                     {"cut.vdb", "ends at byte", "truncated"});
  expect_input_error([&] { read_grids_in_parallel(write("junk.vdb", "definitely not openvdb"), {"a"}); },
                     {"junk.vdb", "OpenVDB"});
  expect_input_error([&] { read_grids_in_parallel(file("none.vdb"), {"a"}); }, {"none.vdb", "cannot open"});
}

}  // namespace
}  // namespace flowscene

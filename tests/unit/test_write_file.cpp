// Atomic output: single files (write_file_atomic) and a run's many files
// (StagingFolder), which a failed run must leave as it found them.
#include "util/errors.h"
#include "util/write_file.h"

#include "temp_dir_test.h"

#include <gtest/gtest.h>

#include <fstream>
#include <sstream>
#include <stdexcept>

namespace flowscene {
namespace {

using WriteFile = testing::TempDirTest;

std::string contents(const std::filesystem::path& p) {
  std::ifstream in(p, std::ios::binary);
  std::ostringstream s;
  s << in.rdbuf();
  return s.str();
}

// Every file below `dir`, relative, sorted.
std::vector<std::string> listing(const std::filesystem::path& dir) {
  std::vector<std::string> files;
  for (const auto& e : std::filesystem::recursive_directory_iterator(dir))
    files.push_back(std::filesystem::relative(e.path(), dir).string() + (e.is_directory() ? "/" : ""));
  std::sort(files.begin(), files.end());
  return files;
}

TEST_F(WriteFile, AFailedRunLeavesTheFolderAsItWas) {
  const auto out = dir_ / "out";
  write_file_atomic(out / "manifest.json", "old manifest");
  write_file_atomic(out / "keep.txt", "a file of the user's");
  const auto before = listing(out);
  try {
    StagingFolder staging(out);
    write_file_atomic(staging.path() / "manifest.json", "new manifest");
    write_file_atomic(staging.path() / "volumes" / "density.vdb", "grid");
    throw InputError("scene.toml", "line 3", "found part way");
  } catch (const InputError&) {
  }
  EXPECT_EQ(listing(out), before);
  EXPECT_EQ(contents(out / "manifest.json"), "old manifest");

  // A folder the run created is removed again.
  const auto fresh = dir_ / "fresh" / "out";
  try {
    StagingFolder staging(fresh);
    write_file_atomic(staging.path() / "report.json", "{}");
    throw RunError("failed");
  } catch (const RunError&) {
  }
  EXPECT_FALSE(std::filesystem::exists(fresh));
}

TEST_F(WriteFile, ACommittedRunMovesEveryFileIntoPlace) {
  const auto out = dir_ / "out";
  write_file_atomic(out / "manifest.json", "old manifest");
  write_file_atomic(out / "keep.txt", "a file of the user's");
  {
    StagingFolder staging(out);
    EXPECT_EQ(staging.path().parent_path(), out);
    write_file_atomic(staging.path() / "manifest.json", "new manifest");
    write_file_atomic(staging.path() / "volumes" / "density.vdb", "grid");
    write_file_atomic(staging.path() / "frames" / "0001" / "reference.png", "png");
    staging.commit();
  }
  EXPECT_EQ(listing(out), (std::vector<std::string>{"frames/", "frames/0001/", "frames/0001/reference.png",
                                                    "keep.txt", "manifest.json", "volumes/", "volumes/density.vdb"}));
  EXPECT_EQ(contents(out / "manifest.json"), "new manifest");
  EXPECT_EQ(contents(out / "keep.txt"), "a file of the user's");
  EXPECT_EQ(contents(out / "volumes" / "density.vdb"), "grid");
}

TEST_F(WriteFile, AFileInTheWayIsOneMessage) {
  write_file_atomic(dir_ / "out", "a file, not a folder");
  try {
    StagingFolder staging(dir_ / "out");
    FAIL() << "a file as the output folder was accepted";
  } catch (const RunError& e) {
    EXPECT_NE(std::string(e.what()).find("out: not a folder"), std::string::npos) << e.what();
  }
  EXPECT_EQ(contents(dir_ / "out"), "a file, not a folder");
}

}  // namespace
}  // namespace flowscene

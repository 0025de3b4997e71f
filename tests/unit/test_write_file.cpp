// Atomic output: single files (write_file_atomic) and a run's many files
// (StagingFolder), which a failed run must leave as it found them.
#include "util/errors.h"
#include "util/write_file.h"

#include "temp_dir_test.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <fstream>
#include <sstream>
#include <string>
#include <vector>

namespace flowscene {
namespace {

class WriteFile : public testing::TempDirTest {
 protected:
  // An output folder holding an earlier run's manifest and one more file.
  std::filesystem::path earlier_run(const std::string& other, const std::string& bytes) const {
    write_file_atomic(dir_ / "out" / "manifest.json", "old manifest");
    write_file_atomic(dir_ / "out" / other, bytes);
    return dir_ / "out";
  }
  // Stages a new manifest and `other`, then commits or, with commit false, fails
  // as a run does part way; returns the commit's RunError message, if any.
  static std::string run_into(const std::filesystem::path& out, const std::filesystem::path& other, bool commit) {
    try {
      StagingFolder staging(out);
      write_file_atomic(staging.path() / "manifest.json", "new manifest");
      write_file_atomic(staging.path() / other, "new");
      if (!commit) throw InputError("scene.toml", "line 3", "found part way");
      staging.commit();
    } catch (const InputError&) {
    } catch (const RunError& e) {
      return e.what();
    }
    return "";
  }
};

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
  const auto out = earlier_run("keep.txt", "a file of the user's");
  const auto before = listing(out);
  EXPECT_EQ(run_into(out, "volumes/density.vdb", false), "");
  EXPECT_EQ(listing(out), before);
  EXPECT_EQ(contents(out / "manifest.json"), "old manifest");

  // Folders the run created are removed again, every one of them.
  EXPECT_EQ(run_into(dir_ / "fresh" / "a" / "out", "report.json", false), "");
  EXPECT_FALSE(std::filesystem::exists(dir_ / "fresh"));
}

// A commit that cannot put every file in place moves none of them: here a file
// stands where the run's povray folder is to go.
TEST_F(WriteFile, ARefusedCommitMovesNothing) {
  const auto out = earlier_run("povray", "a file in the way");
  const auto before = listing(out);
  const std::string message = run_into(out, "povray/scene.pov", true);
  EXPECT_NE(message.find("povray: not a folder, so povray/scene.pov cannot be written there"), std::string::npos)
      << message;
  EXPECT_EQ(listing(out), before);
  EXPECT_EQ(contents(out / "manifest.json"), "old manifest");
}

// Messages name files where they will be; files of an earlier run that this
// run did not make again can be removed on commit.
TEST_F(WriteFile, MessagesNameTheDestinationAndStaleFilesGo) {
  const auto out = dir_ / "out";
  write_file_atomic(out / "povray.png", "an earlier run's image");
  write_file_atomic(out / "reference.png", "an earlier reference");
  StagingFolder staging(out);
  const std::string inside = (staging.path() / "povray.log").string();
  EXPECT_EQ(staging.shown("see " + inside + " and " + inside), "see " + (out / "povray.log").string() + " and " +
                                                                   (out / "povray.log").string());
  write_file_atomic(staging.path() / "reference.png", "this run's reference");
  staging.remove_on_commit("povray.png");
  staging.remove_on_commit("reference.png");  // made again: kept
  staging.commit();
  EXPECT_EQ(listing(out), (std::vector<std::string>{"reference.png"}));
  EXPECT_EQ(contents(out / "reference.png"), "this run's reference");
}

// A run killed by a signal leaves its staging folder; the next run removes it
// (its process is gone), but not one of a process still running.
TEST_F(WriteFile, AbandonedStagingFoldersAreRemoved) {
  const auto out = dir_ / "out";
  // Process ids above the kernel's largest (4194304 at most) belong to nobody.
  std::filesystem::create_directories(out / ".flowscene-staging-999999999-abcdef" / "volumes");
  const auto own = out / (".flowscene-staging-" + std::to_string(::getpid()) + "-ghijkl");
  std::filesystem::create_directories(own);
  {
    StagingFolder staging(out);
    staging.commit();
  }
  EXPECT_FALSE(std::filesystem::exists(out / ".flowscene-staging-999999999-abcdef"));
  EXPECT_TRUE(std::filesystem::exists(own));
}

TEST_F(WriteFile, ACommittedRunMovesEveryFileIntoPlace) {
  const auto out = earlier_run("keep.txt", "a file of the user's");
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

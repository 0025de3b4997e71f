// Atomic file writes: every output is written to a temporary name beside its
// destination and renamed into place, so a failed run leaves no partial file;
// a StagingFolder does the same for a run that writes many files.
#pragma once

#include <filesystem>
#include <functional>
#include <string>
#include <string_view>
#include <vector>

namespace flowscene {

// Writes bytes to path atomically; creates the parent folder. Throws RunError.
void write_file_atomic(const std::filesystem::path& path, std::string_view bytes);

// Calls write(tmp_path) and renames tmp_path to path on success (for libraries that
// write files themselves, such as OpenVDB). Throws RunError.
void write_via_temp(const std::filesystem::path& path, const std::function<void(const std::filesystem::path&)>& write);

// The files of one run (an exported scene, its renders and report), written first
// into a hidden folder inside `destination` and moved into place together by
// commit(). A run that throws before commit() leaves `destination` as it found
// it: the earlier files there are kept and none of this run's is added (folders
// the run created are removed again while empty). A run killed by a signal
// leaves its staging folder; the next run into the same destination removes it.
class StagingFolder {
 public:
  // Creates destination (if missing) and the staging folder in it. Throws
  // UsageError for an empty destination, RunError when a folder cannot be made.
  explicit StagingFolder(std::filesystem::path destination);
  ~StagingFolder();
  StagingFolder(const StagingFolder&) = delete;
  StagingFolder& operator=(const StagingFolder&) = delete;

  // Where the run writes its files, laid out as they are to appear in destination.
  const std::filesystem::path& path() const { return staging_; }
  // `text` with the staging folder's path replaced by the destination's: for
  // messages, which should name files where they will be.
  std::string shown(std::string text) const;
  // A file of an earlier run that this run's commit() removes (relative to the
  // destination): an image its renderer failed to make again, say.
  void remove_on_commit(const std::filesystem::path& relative) { stale_.push_back(relative); }
  // Moves every staged file to its place in destination (replacing a file of the
  // same name) and removes the staging folder. Every target is checked before
  // the first file moves, so a commit that is refused changes nothing. Throws
  // RunError.
  void commit();

 private:
  std::filesystem::path destination_, staging_;
  std::vector<std::filesystem::path> created_;  // folders this run created, outermost first
  std::vector<std::filesystem::path> stale_;
  bool committed_ = false;
};

}  // namespace flowscene

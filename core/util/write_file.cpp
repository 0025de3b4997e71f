#include "util/write_file.h"

#include "util/errors.h"

#include <algorithm>
#include <cerrno>
#include <cstdlib>
#include <cstring>
#include <fstream>
#include <vector>

#include <signal.h>
#include <unistd.h>

namespace flowscene {

void write_via_temp(const std::filesystem::path& path, const std::function<void(const std::filesystem::path&)>& write) {
  std::error_code ec;
  if (path.has_parent_path()) std::filesystem::create_directories(path.parent_path(), ec);
  if (ec) throw RunError(path.parent_path().string() + ": cannot create folder: " + ec.message());
  std::filesystem::path tmp = path;
  tmp += ".tmp";
  try {
    write(tmp);
  } catch (...) {
    std::filesystem::remove(tmp, ec);
    throw;
  }
  std::filesystem::rename(tmp, path, ec);
  if (ec) {
    std::filesystem::remove(tmp, ec);
    throw RunError(path.string() + ": cannot write: " + ec.message());
  }
}

void write_file_atomic(const std::filesystem::path& path, std::string_view bytes) {
  write_via_temp(path, [&](const std::filesystem::path& tmp) {
    std::ofstream out(tmp, std::ios::binary);
    out.write(bytes.data(), std::streamsize(bytes.size()));
    out.close();
    if (!out) throw RunError(path.string() + ": cannot write");
  });
}

namespace {
constexpr std::string_view staging_prefix = ".flowscene-staging-";

// Removes the staging folders of earlier runs into `folder` that were killed
// (their process is gone), so that a cancelled render does not leave gigabytes
// behind, hidden. A name's process id is the part after the prefix.
void remove_abandoned_staging(const std::filesystem::path& folder) {
  std::error_code ec;
  for (auto it = std::filesystem::directory_iterator(folder, ec); !ec && it != std::filesystem::directory_iterator();
       it.increment(ec)) {
    const std::string name = it->path().filename().string();
    if (name.rfind(staging_prefix, 0) != 0) continue;
    const long pid = std::strtol(name.c_str() + staging_prefix.size(), nullptr, 10);
    if (pid > 0 && ::kill(pid_t(pid), 0) != 0 && errno == ESRCH) {
      std::error_code ignored;
      std::filesystem::remove_all(it->path(), ignored);
    }
  }
}

// Moves `from` to `to` (a file), across file systems too: there it is copied
// through write_via_temp, so `to` is never half written. Throws RunError.
void move_file(const std::filesystem::path& from, const std::filesystem::path& to) {
  std::error_code ec;
  std::filesystem::rename(from, to, ec);
  if (ec == std::errc::cross_device_link) {
    write_via_temp(to, [&](const std::filesystem::path& tmp) {
      std::error_code copy;
      std::filesystem::copy_file(from, tmp, std::filesystem::copy_options::overwrite_existing, copy);
      if (copy) throw RunError(to.string() + ": cannot copy into place: " + copy.message());
    });
    std::filesystem::remove(from, ec);
  } else if (ec) {
    throw RunError(to.string() + ": cannot move into place: " + ec.message());
  }
}
}  // namespace

StagingFolder::StagingFolder(std::filesystem::path destination) : destination_(std::move(destination)) {
  namespace fs = std::filesystem;
  if (destination_.empty()) throw UsageError("--out: the output folder must not be empty");
  std::error_code ec;
  if (fs::exists(destination_, ec) && !fs::is_directory(destination_, ec))
    throw RunError(destination_.string() + ": not a folder");
  // The folders to create, outermost first, so that a failed run removes them all.
  for (fs::path p = destination_; !p.empty() && !fs::exists(p, ec); p = p.parent_path()) {
    created_.insert(created_.begin(), p);
    if (p == p.parent_path()) break;
  }
  fs::create_directories(destination_, ec);
  if (ec) {
    const std::string why = ec.message();
    throw RunError(destination_.string() + ": cannot create folder: " + why);
  }
  remove_abandoned_staging(destination_);
  // A unique name: the process id says whose it is, mkdtemp that no other run
  // (another container with the same id, say) shares it.
  std::string name = (destination_ / (std::string(staging_prefix) + std::to_string(::getpid()) + "-XXXXXX")).string();
  if (!::mkdtemp(name.data())) {
    const std::string why = std::strerror(errno);
    for (auto p = created_.rbegin(); p != created_.rend(); ++p) fs::remove(*p, ec);
    throw RunError(destination_.string() + ": cannot create a staging folder: " + why);
  }
  staging_ = name;
}

StagingFolder::~StagingFolder() {
  if (committed_) return;
  try {
    std::error_code ec;
    std::filesystem::remove_all(staging_, ec);
    for (auto p = created_.rbegin(); p != created_.rend(); ++p)
      if (std::filesystem::is_empty(*p, ec)) std::filesystem::remove(*p, ec);
  } catch (...) {
    // Nothing to add to the error that unwinds; at worst a folder stays.
  }
}

std::string StagingFolder::shown(std::string text) const {
  const std::string from = staging_.string(), to = destination_.string();
  for (std::size_t at = text.find(from); at != std::string::npos; at = text.find(from, at + to.size()))
    text.replace(at, from.size(), to);
  return text;
}

void StagingFolder::commit() {
  namespace fs = std::filesystem;
  std::error_code ec;
  std::vector<fs::path> files;  // relative to the staging folder, in a fixed order
  for (auto it = fs::recursive_directory_iterator(staging_, ec); !ec && it != fs::recursive_directory_iterator();
       it.increment(ec))
    if (it->is_regular_file(ec)) files.push_back(it->path().lexically_relative(staging_));
  if (ec) throw RunError(staging_.string() + ": cannot list the files written: " + ec.message());
  std::sort(files.begin(), files.end());
  // Every target first: its folders are folders (or missing) and it is no folder.
  for (const fs::path& file : files) {
    for (fs::path folder = file.parent_path(); !folder.empty(); folder = folder.parent_path())
      if (fs::exists(destination_ / folder, ec) && !fs::is_directory(destination_ / folder, ec))
        throw RunError((destination_ / folder).string() + ": not a folder, so " + file.string() +
                       " cannot be written there");
    if (fs::is_directory(destination_ / file, ec))
      throw RunError((destination_ / file).string() + ": a folder is where a file is to go");
  }
  for (const fs::path& file : files) {
    const fs::path to = destination_ / file;
    fs::create_directories(to.parent_path(), ec);
    if (ec) throw RunError(to.parent_path().string() + ": cannot create folder: " + ec.message());
    move_file(staging_ / file, to);
  }
  for (const fs::path& file : stale_)
    if (!std::binary_search(files.begin(), files.end(), file)) fs::remove(destination_ / file, ec);
  committed_ = true;
  fs::remove_all(staging_, ec);
}

}  // namespace flowscene

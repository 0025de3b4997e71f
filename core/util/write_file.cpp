#include "util/write_file.h"

#include "util/errors.h"

#include <algorithm>
#include <fstream>
#include <vector>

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

StagingFolder::StagingFolder(std::filesystem::path destination) : destination_(std::move(destination)) {
  namespace fs = std::filesystem;
  std::error_code ec;
  if (fs::exists(destination_, ec) && !fs::is_directory(destination_, ec))
    throw RunError(destination_.string() + ": not a folder");
  created_destination_ = fs::create_directories(destination_, ec);
  if (ec) throw RunError(destination_.string() + ": cannot create folder: " + ec.message());
  // The process id keeps two runs into one folder from sharing a staging folder.
  staging_ = destination_ / (".flowscene-staging-" + std::to_string(::getpid()));
  fs::remove_all(staging_, ec);  // left by a killed run with this id
  fs::create_directory(staging_, ec);
  if (ec) {
    if (created_destination_) fs::remove(destination_, ec);
    throw RunError(staging_.string() + ": cannot create folder: " + ec.message());
  }
}

StagingFolder::~StagingFolder() {
  if (committed_) return;
  std::error_code ec;
  std::filesystem::remove_all(staging_, ec);
  if (created_destination_ && std::filesystem::is_empty(destination_, ec)) std::filesystem::remove(destination_, ec);
}

void StagingFolder::commit() {
  namespace fs = std::filesystem;
  std::error_code ec;
  std::vector<fs::path> files;  // relative to the staging folder, in a fixed order
  for (auto it = fs::recursive_directory_iterator(staging_, ec); !ec && it != fs::recursive_directory_iterator();
       it.increment(ec))
    if (it->is_regular_file(ec)) files.push_back(fs::relative(it->path(), staging_, ec));
  if (ec) throw RunError(staging_.string() + ": cannot list the files written: " + ec.message());
  std::sort(files.begin(), files.end());
  for (const fs::path& file : files) {
    const fs::path to = destination_ / file;
    fs::create_directories(to.parent_path(), ec);
    if (!ec) fs::rename(staging_ / file, to, ec);
    if (ec) throw RunError(to.string() + ": cannot move into place: " + ec.message());
  }
  committed_ = true;
  fs::remove_all(staging_, ec);
}

}  // namespace flowscene

// A file's format by its name: readers and writers choose by extension.
#pragma once

#include <cctype>
#include <filesystem>
#include <string>

namespace flowscene {

// The extension of path in lower case, with its dot (".vtk"); empty if none.
inline std::string lower_extension(const std::filesystem::path& path) {
  std::string ext = path.extension().string();
  for (char& c : ext) c = char(std::tolower(static_cast<unsigned char>(c)));
  return ext;
}

}  // namespace flowscene

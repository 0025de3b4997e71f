// Atomic file writes: every output is written to a temporary name beside its
// destination and renamed into place, so a failed run leaves no partial file.
#pragma once

#include <filesystem>
#include <functional>
#include <string_view>

namespace flowscene {

// Writes bytes to path atomically; creates the parent folder. Throws RunError.
void write_file_atomic(const std::filesystem::path& path, std::string_view bytes);

// Calls write(tmp_path) and renames tmp_path to path on success (for libraries that
// write files themselves, such as OpenVDB). Throws RunError.
void write_via_temp(const std::filesystem::path& path, const std::function<void(const std::filesystem::path&)>& write);

}  // namespace flowscene

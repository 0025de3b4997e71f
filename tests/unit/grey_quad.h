// A flat grey diffuse quad for render tests that need a surface to light and
// shadow: two triangles in the manifest's meshes, albedo 0.5.
#pragma once

#include "scene/manifest.h"

#include <array>
#include <cstdint>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <string>

namespace flowscene::testing {

// Adds meshes/NAME.bin with corners c[0..3] (in order around the quad) to m.
inline void add_grey_quad(Manifest& m, const std::filesystem::path& dir, const std::string& name,
                          const std::array<std::array<float, 3>, 4>& c) {
  const MeshDesc quad{name, "meshes/" + name + ".bin", 4, 2, true, Shading::diffuse};
  m.meshes.push_back(quad);
  const MeshLayout l = mesh_layout(quad);
  std::string bytes(l.total, '\0');
  const std::uint32_t tri[6] = {0, 1, 2, 0, 2, 3};
  const float col[6] = {0.5f, 0.5f, 0.5f, 0.5f, 0.5f, 0.5f};
  std::memcpy(&bytes[l.positions], c.data(), 12 * sizeof(float));
  std::memcpy(&bytes[l.triangles], tri, sizeof tri);
  std::memcpy(&bytes[l.color], col, sizeof col);
  std::filesystem::create_directories(dir / "meshes");
  std::ofstream(dir / quad.file, std::ios::binary) << bytes;
}

}  // namespace flowscene::testing

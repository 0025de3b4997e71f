// Writes an exported scene: the self-contained folder that every renderer reads.
//
//   OUT/manifest.json             the scene description (docs/manifest.md)
//   OUT/curves/NAME.bin           curve sets: offsets, positions, radius, colour
//   OUT/volumes/density.vdb       OpenVDB float grid "density"
//   OUT/povray/scene.pov          POV-Ray scene (+ flowscene.inc, curves_NAME.inc,
//                                 density.df3), rendered from inside OUT/povray
#pragma once

#include "scene/build_scene.h"
#include "scene/manifest.h"
#include "scene/scene_spec.h"

#include <filesystem>

namespace flowscene {

// Writes everything and returns the manifest it wrote.
Manifest export_scene(const SceneSpec& spec, const BuiltScene& built, const std::filesystem::path& out_dir);

}  // namespace flowscene

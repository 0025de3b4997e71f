// Writes the POV-Ray version of an exported scene into OUT/povray/, from the
// manifest and the files it names (never from in-memory state), using the macros
// of povray_templates/flowscene.inc.
#pragma once

#include "scene/manifest.h"

#include <filesystem>

namespace flowscene {

// Writes scene.pov, flowscene.inc, one curves_NAME.inc per curve set and one df3 per
// volume. Returns the path of scene.pov.
std::filesystem::path write_povray_scene(const Manifest& manifest, const std::filesystem::path& scene_dir);

}  // namespace flowscene

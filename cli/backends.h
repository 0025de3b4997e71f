// The external production renderers, run as child processes on an exported scene.
//
// Blender renders through the add-on's headless entry point
// (blender_addon/render_headless.py); POV-Ray renders OUT/povray/scene.pov from
// inside that folder. Each writes its log beside the image. The programs are found
// on PATH; FLOWSCENE_BLENDER and FLOWSCENE_POVRAY override them, and
// FLOWSCENE_BLENDER_ADDON_DIR overrides where the add-on is.
#pragma once

#include <filesystem>

namespace flowscene {

struct BackendRun {
  double seconds = 0;
};

// Both throw RunError naming the program, its exit status and the log file.
BackendRun render_with_blender(const std::filesystem::path& manifest, const std::filesystem::path& out_png);
// transparent: an RGBA image whose alpha is the coverage (POV-Ray's +UA).
BackendRun render_with_povray(const std::filesystem::path& scene_dir, const std::filesystem::path& out_png, int width,
                              int height, int aa_depth, bool transparent = false);

}  // namespace flowscene

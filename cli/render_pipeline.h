// What `flowscene demo` and `flowscene render` do: build the scene's artifacts,
// export them, render with each requested backend, compare each against the
// reference and write report.json.
#pragma once

#include "scene/scene_spec.h"

#include <filesystem>
#include <string>
#include <vector>

namespace flowscene {

struct RenderRequest {
  std::filesystem::path out_dir;
  std::vector<std::string> backends{"reference", "blender", "povray"};
  int width = 0, height = 0;  // 0: the scene's size
  bool validation = false;    // force validation mode (emission-only materials)
  bool export_only = false;
  int frames = 0;             // > 0: an animation of this many frames (planes with animate = true move)
};

// Returns the process exit code (0, or 1 if a backend failed; the others still run).
int run_render(SceneSpec spec, const RenderRequest& request);

// Parses "reference,blender,povray"; throws UsageError on an unknown name.
std::vector<std::string> parse_backends(const std::string& text);

// Parses "WxH"; throws UsageError.
void parse_size(const std::string& text, int& width, int& height);

}  // namespace flowscene

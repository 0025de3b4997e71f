// `flowscene accuracy --render SCENE`: error against run time for rendering. The
// scene is exported once; then each renderer draws it at a range of settings —
// the reference caster's and POV-Ray's ray-march step (POV-Ray's media samples
// follow from it), Blender's sample count — and each image is compared with that
// renderer's own converged image (a very small step, many samples). Writes
// DIR/accuracy_render.json (rows: renderer, setting, value, rmse, psnr, seconds)
// and DIR/accuracy_render.svg (error against seconds), and prints the table.
#pragma once

#include "scene/scene_spec.h"

#include <filesystem>
#include <string>
#include <vector>

namespace flowscene {

struct RenderAccuracyRequest {
  std::filesystem::path out_dir;
  std::vector<std::string> backends{"reference"};
  int width = 0, height = 0;  // 0: the scene's size
};

int run_render_accuracy(SceneSpec spec, const RenderAccuracyRequest& request);

}  // namespace flowscene

// The resampling check of `flowscene render` for curvilinear fields: Blender and
// POV-Ray draw the scene's volumes from uniform OpenVDB grids resampled from the
// curvilinear cells, so the reference renders each such volume twice, alone, with
// the scene's camera: from the exported grid (the reference ray caster) and on the
// curvilinear cells themselves (render/curvilinear_volume.h, seed 002). Their
// difference is the resampling error as a picture shows it.
#pragma once

#include "scene/build_scene.h"
#include "scene/manifest.h"

#include <nlohmann/json.hpp>

#include <filesystem>

namespace flowscene {

// Writes OUT/resampling/NAME_cells.png and NAME_grid.png for each scalar volume of
// a curvilinear field and returns, per volume, the PSNR between them and the two
// render times. An empty array when the field is not curvilinear.
nlohmann::ordered_json check_resampling_in_images(const BuiltScene& built, const Manifest& manifest,
                                                  const std::filesystem::path& out);

}  // namespace flowscene

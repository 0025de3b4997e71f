#include "resampling_check.h"

#include "field/curvilinear_grid.h"
#include "render/compare.h"
#include "render/curvilinear_volume.h"
#include "render/raycaster.h"
#include "util/write_file.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <iostream>

namespace flowscene {

namespace {

double seconds_since(std::chrono::steady_clock::time_point t0) {
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
}

// The quantity at every node of every block; 0 where it has no value, as the
// exported grid's inactive voxels read.
std::vector<std::vector<float>> quantity_at_nodes(const CurvilinearGrid& grid, Quantity q, const Vec3& free_stream) {
  std::vector<std::vector<float>> values;
  for (const auto& block : grid.blocks()) {
    values.emplace_back(block.dims.count(), 0.0f);
    for (std::size_t n = 0; n < block.dims.count(); ++n)
      if (const auto v = evaluate_quantity(grid, q, block.node(n), free_stream)) values.back()[n] = float(*v);
  }
  return values;
}

}  // namespace

nlohmann::ordered_json check_resampling_in_images(const BuiltScene& built, const Manifest& manifest,
                                                  const std::filesystem::path& out) {
  nlohmann::ordered_json report = nlohmann::ordered_json::array();
  const auto* grid = dynamic_cast<const CurvilinearGrid*>(built.field.get());
  if (!grid) return report;
  const std::filesystem::path dir = out / "resampling";
  for (const BuiltVolume& v : built.volumes) {
    if (!v.cell_quantity) continue;
    const auto desc = std::find_if(manifest.volumes.begin(), manifest.volumes.end(),
                                   [&](const VolumeDesc& d) { return d.name == v.name; });
    if (desc == manifest.volumes.end()) continue;
    std::cerr << "reference: " << v.name << " on the curvilinear cells and on the exported grid\n";

    // The exported grid alone: a manifest with this one volume and nothing else.
    Manifest alone = manifest;
    alone.curves.clear(), alone.meshes.clear(), alone.glyphs.clear(), alone.overlays.clear();
    alone.trace_volumes.clear(), alone.isosurfaces.clear();
    alone.camera.aperture_radius = 0;  // a pinhole, as the cell renderer's: the lens's blur is no resampling error
    alone.render.style = {};
    alone.volumes = {*desc};
    alone.volumes[0].file = "../" + desc->file;
    const std::filesystem::path alone_file = dir / (v.name + ".json");
    write_file_atomic(alone_file, manifest_to_json(alone));
    ReferenceOptions one_ray;
    one_ray.aa_max = 1;
    auto t0 = std::chrono::steady_clock::now();
    const Image from_grid = render_reference(alone_file, one_ray);
    const double grid_seconds = seconds_since(t0);

    CurvilinearVolumeOptions o;
    o.node_values = quantity_at_nodes(*grid, *v.cell_quantity, v.free_stream);
    o.desc = *desc;
    o.max_step = desc->step_voxels * v.voxel;  // the grid march's sample spacing
    if (v.per_cell) o.attenuation = CellAttenuation::per_cell, o.cell_length = v.voxel;
    o.background = manifest.render.background;
    t0 = std::chrono::steady_clock::now();
    CurvilinearVolumeStats stats;
    const Image on_cells = render_curvilinear_volume(*grid, o, manifest.camera, manifest.render.width,
                                                     manifest.render.height, &stats);
    const double cell_seconds = seconds_since(t0);

    write_image(dir / (v.name + "_grid.png"), from_grid);
    write_image(dir / (v.name + "_cells.png"), on_cells);
    const ImageMetrics m = compare_images(read_image(dir / (v.name + "_grid.png")), read_image(dir / (v.name + "_cells.png")));
    report.push_back({{"volume", v.name},
                      {"psnr_grid_vs_cells", std::isfinite(m.psnr) ? m.psnr : 999.0},
                      {"rmse", m.rmse},
                      {"grid_image", "resampling/" + v.name + "_grid.png"},
                      {"cells_image", "resampling/" + v.name + "_cells.png"},
                      {"grid_seconds", grid_seconds},
                      {"cells_seconds", cell_seconds},
                      {"cells_crossed", stats.cells_crossed},
                      {"rays_lost", stats.lost}});
  }
  return report;
}

}  // namespace flowscene

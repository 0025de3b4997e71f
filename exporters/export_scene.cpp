#include "exporters/export_scene.h"

#include "exporters/povray_writer.h"
#include "io/vdb_writer.h"
#include "render/image.h"
#include "util/write_file.h"
#include "util/errors.h"

#include <openvdb/openvdb.h>
#include <openvdb/io/File.h>

#include <bit>
#include <cstring>

namespace flowscene {

static_assert(std::endian::native == std::endian::little, "curves files are little-endian");

namespace {

std::string curves_bytes(const BuiltTubes& t) {
  const CurveSet& c = t.curves;
  CurvesLayout l = curves_layout(c.curves(), c.points());
  std::string bytes(l.total, '\0');
  std::memcpy(&bytes[l.offsets], c.offsets.data(), 4 * c.offsets.size());
  std::vector<float> buf(3 * c.points());
  for (std::size_t i = 0; i < c.points(); ++i) {
    buf[3 * i] = float(c.positions[i].x);
    buf[3 * i + 1] = float(c.positions[i].y);
    buf[3 * i + 2] = float(c.positions[i].z);
  }
  std::memcpy(&bytes[l.positions], buf.data(), 4 * buf.size());
  std::memcpy(&bytes[l.radius], t.radius.data(), 4 * t.radius.size());
  for (std::size_t i = 0; i < c.points(); ++i)
    for (int k = 0; k < 3; ++k) buf[3 * i + k] = float(t.color[i][k]);
  std::memcpy(&bytes[l.color], buf.data(), 4 * buf.size());
  return bytes;
}

}  // namespace

Manifest export_scene(const SceneSpec& spec, const BuiltScene& built, const std::filesystem::path& out_dir) {
  Manifest m;
  m.scene_name = spec.name;
  m.bounds = built.bounds;
  m.camera = spec.camera;
  m.lights = spec.lights;
  m.render = spec.render;
  const Shading shading = spec.render.validation ? Shading::emission : Shading::diffuse;

  for (const auto& t : built.tubes) {
    CurvesDesc d;
    d.name = t.name;
    d.file = "curves/" + t.name + ".bin";
    d.curves = t.curves.curves();
    d.points = t.curves.points();
    d.shading = shading;
    write_file_atomic(out_dir / d.file, curves_bytes(t));
    m.curves.push_back(d);
  }

  if (built.density) {
    VolumeDesc v;
    v.name = "density";
    v.file = "volumes/density.vdb";
    v.grid = built.density->getName();
    v.emission_color = spec.density->emission_color;
    v.emission = spec.density->emission;
    v.absorption = spec.density->absorption;
    v.step_voxels = spec.density->step_voxels;
    write_vdb(out_dir / v.file, {built.density});
    m.volumes.push_back(v);
  }
  for (const auto& b : built.volumes) {
    VolumeDesc v;
    v.name = b.name;
    v.file = "volumes/" + b.name + ".vdb";
    v.grid = b.name;
    v.value_min = b.value_min, v.value_max = b.value_max;
    v.normalization = b.normalization;
    v.transfer = b.transfer;
    v.emission = b.emission, v.absorption = b.absorption, v.step_voxels = b.step_voxels;
    openvdb::GridPtrVec grids{b.grid};
    if (b.color) {
      v.color_grid = b.color->getName();
      grids.push_back(b.color);
    }
    write_vdb(out_dir / v.file, grids);
    if (!b.legend_png.empty()) write_image(out_dir / b.legend_png, b.legend);
    m.volumes.push_back(v);
  }

  write_file_atomic(out_dir / "manifest.json", manifest_to_json(m));
  // The POV-Ray scene is written from the exported files, as every renderer reads them.
  write_povray_scene(read_manifest(out_dir / "manifest.json"), out_dir);
  return m;
}

}  // namespace flowscene

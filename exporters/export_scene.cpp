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

// Packs points, vectors or colours (anything indexed [0..2]) as float32 x3 at `at`.
template <typename Triples>
void put_triples(std::string& bytes, std::size_t at, const Triples& items) {
  std::vector<float> buf(3 * items.size());
  for (std::size_t i = 0; i < items.size(); ++i)
    for (int k = 0; k < 3; ++k) buf[3 * i + std::size_t(k)] = float(items[i][k]);
  if (!buf.empty()) std::memcpy(&bytes[at], buf.data(), 4 * buf.size());
}

std::string curves_bytes(const BuiltTubes& t) {
  const CurveSet& c = t.curves;
  CurvesLayout l = curves_layout(c.curves(), c.points());
  std::string bytes(l.total, '\0');
  std::memcpy(&bytes[l.offsets], c.offsets.data(), 4 * c.offsets.size());
  put_triples(bytes, l.positions, c.positions);
  if (!t.radius.empty()) std::memcpy(&bytes[l.radius], t.radius.data(), 4 * t.radius.size());
  put_triples(bytes, l.color, t.color);
  return bytes;
}

// Writes a mesh file (docs/manifest.md, "Meshes") and returns its description.
MeshDesc write_mesh(const std::filesystem::path& out_dir, const std::string& name, const std::string& file,
                    const TriangleMesh& mesh, Shading shading) {
  MeshDesc d;
  d.name = name;
  d.file = file;
  d.vertices = mesh.positions.size();
  d.triangles = mesh.triangles.size();
  d.face_colors = mesh.face_colors;
  d.shading = shading;
  const MeshLayout l = mesh_layout(d);
  std::string bytes(l.total, '\0');
  put_triples(bytes, l.positions, mesh.positions);
  if (!mesh.triangles.empty()) std::memcpy(&bytes[l.triangles], mesh.triangles.data(), 12 * mesh.triangles.size());
  put_triples(bytes, l.color, mesh.colors);
  write_file_atomic(out_dir / d.file, bytes);
  return d;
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

  for (const auto& b : built.trace_volumes) {
    TraceVolumeDesc d = b.desc;
    d.file = "volumes/" + b.name + ".vdb";
    d.appearance = "appearance/" + b.name + ".png";
    write_vdb(out_dir / d.file, b.volume.grids());
    write_image(out_dir / d.appearance, b.appearance.image);
    // The tuples as image tiles, for Blender (scene/manifest.h).
    const TupleAtlas atlas = make_tuple_atlas(b.volume);
    d.atlas = "volumes/" + b.name + "_tuples.exr";
    write_float_exr(out_dir / d.atlas, atlas.width(), atlas.height(), 4, atlas.tuples);
    if (!atlas.normals.empty()) {
      d.atlas_normal = "volumes/" + b.name + "_normals.exr";
      write_float_exr(out_dir / d.atlas_normal, atlas.width(), atlas.height(), 3, atlas.normals);
    }
    d.atlas_dims = {atlas.nx, atlas.ny, atlas.nz};
    d.atlas_tiles = {atlas.columns, atlas.rows};
    d.atlas_origin = atlas.origin;
    d.atlas_voxel = atlas.voxel;
    m.trace_volumes.push_back(d);
  }

  for (const auto& b : built.isosurfaces) {
    IsosurfaceDesc d = b.desc;
    d.file = "isosurfaces/" + b.name + ".vdb";
    write_vdb(out_dir / d.file, {b.grid.grid});
    m.isosurfaces.push_back(d);
  }

  for (const auto& b : built.meshes) m.meshes.push_back(write_mesh(out_dir, b.name, "meshes/" + b.name + ".bin", b.mesh, shading));
  for (const auto& g : built.glyphs) {
    GlyphsDesc d;
    d.name = g.name;
    d.file = "glyphs/" + g.name + ".bin";
    d.instances = g.instances.size();
    d.shading = shading;
    d.shape = write_mesh(out_dir, g.name + "_shape", "glyphs/" + g.name + "_shape.bin", g.shape, shading);
    const GlyphsLayout l = glyphs_layout(d.instances);
    std::string bytes(l.total, '\0');
    put_triples(bytes, l.position, g.instances.position);
    put_triples(bytes, l.vector, g.instances.vector);
    put_triples(bytes, l.color, g.instances.color);
    write_file_atomic(out_dir / d.file, bytes);
    m.glyphs.push_back(d);
  }
  for (const auto& o : built.overlays) {
    OverlayDesc d{o.name, "overlays/" + o.name + ".png", o.rect};
    write_image(out_dir / d.file, o.image);
    m.overlays.push_back(d);
  }

  write_file_atomic(out_dir / "manifest.json", manifest_to_json(m));
  // The POV-Ray scene is written from the exported files, as every renderer reads them.
  write_povray_scene(read_manifest(out_dir / "manifest.json"), out_dir);
  return m;
}

}  // namespace flowscene

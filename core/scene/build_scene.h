// The plan, foundation subset: turns a SceneSpec into the artifacts its looks use.
//
// Only what some look needs is computed: streamline sets that no tube references
// are not traced, the density volume exists only when a density look does, and
// each scalar_volume look computes its one quantity (no velocity, vorticity or
// LIC grid unless a look shows it).
#pragma once

#include "field/derived_quantities.h"
#include "render/image.h"
#include "scene/scene_spec.h"
#include "shape/appearance_texture.h"
#include "shape/mesh.h"
#include "shape/simplify.h"
#include "trace/curve_set.h"
#include "util/progress.h"
#include "volume/resampling_error.h"
#include "volume/isosurface_volume.h"
#include "volume/trace_volume.h"

#include <openvdb/openvdb.h>

#include <map>
#include <memory>
#include <optional>
#include <string>
#include <vector>

namespace flowscene {

struct BuiltTubes {
  std::string name;  // streamline set name
  CurveSet curves;
  std::vector<float> radius;  // per point, world units
  std::vector<Rgb> color;     // per point, linear RGB
  TraceStats stats;
  SimplifyReport simplified;  // points before and after, and the error it cost
};

// A scalar volume look, computed: its sparse grid and the transfer table that
// shows it.
struct BuiltVolume {
  std::string name;  // grid and file name (the quantity, made unique)
  openvdb::FloatGrid::Ptr grid;
  openvdb::Vec3SGrid::Ptr color;  // vector volumes: the HLS colour per voxel (grid NAME_color)
  std::string legend_png;          // vector volumes: the hue-wheel legend, written beside the manifest
  Image legend;
  double value_min = 0, value_max = 1;
  std::string normalization;  // what the values mean, when not a field quantity (line densities)
  TransferTable transfer;
  double emission = 1, absorption = 1, step_voxels = 0.5;
  long long active_voxels = 0, lattice_voxels = 0;
  // A field quantity from a curvilinear grid: what resampling onto the lattice cost,
  // and the quantity itself, so the reference can also render it on the cells.
  std::optional<ResamplingError> resampling;
  std::optional<Quantity> cell_quantity;
  Vec3 free_stream;
  bool per_cell = false;  // attenuation = "per_cell"
  double voxel = 0;       // lattice spacing, world units
};

// A surface look's triangles (a section's bands).
struct BuiltMesh {
  std::string name;
  TriangleMesh mesh;
};

// A glyph look: one shape, many instances (arrows on a plane, cones along lines).
struct BuiltGlyphs {
  std::string name;
  TriangleMesh shape;
  GlyphInstances instances;
};

// An image over the picture (a colour bar), with its place as fractions of the
// picture, already aligned to whole pixels of the render size.
struct BuiltOverlay {
  std::string name;
  Image image;
  std::array<double, 4> rect{0, 0, 1, 1};
};

// A trace_volume look: the voxelized thick lines, the appearance texture and how
// the renderers combine them (the manifest's description, files not yet named).
struct BuiltTraceVolume {
  std::string name;
  TraceVolume volume;
  AppearanceTexture appearance;
  TraceVolumeDesc desc;
  long long lines = 0;
};

// An isosurface look: its banded grid and how it is drawn (files not yet named).
struct BuiltIsosurface {
  std::string name;
  IsosurfaceGrid grid;
  IsosurfaceDesc desc;
  double value_min = 0, value_max = 0;  // the quantity's range over the lattice
};

struct BuiltScene {
  std::shared_ptr<const Field> field;  // the scene's field, for checks after export
  Bounds3 bounds;
  std::vector<BuiltTubes> tubes;
  openvdb::FloatGrid::Ptr density;  // null when no density look
  std::vector<BuiltVolume> volumes;  // one per scalar_volume look
  std::vector<BuiltTraceVolume> trace_volumes;
  std::vector<BuiltIsosurface> isosurfaces;
  std::vector<BuiltMesh> meshes;      // sections
  std::vector<BuiltGlyphs> glyphs;    // arrows, cones along lines
  std::vector<BuiltOverlay> overlays;  // colour bars
  std::vector<std::pair<std::string, double>> stage_seconds;  // in pipeline order
};

BuiltScene build_scene(const SceneSpec& spec, const ProgressCallback& progress = {});

}  // namespace flowscene

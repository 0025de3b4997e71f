// The plan: what a scene computes and writes, and for which look; and what it
// leaves out because no look needs it. `flowscene plan SCENE` prints it;
// build_scene and export_scene follow the same rules (the volume names below are
// shared), and a test checks the plan's files against a real export.
#pragma once

#include "scene/scene_spec.h"
#include "volume/trace_volume.h"

#include <string>
#include <vector>

namespace flowscene {

struct PlannedStep {
  std::string artifact;               // e.g. "streamlines.core", "volume helicity"
  std::string detail;                 // how it is computed
  std::vector<std::string> used_by;   // the looks that need it, e.g. "looks[0] tube"
  std::vector<std::string> files;     // what it writes, relative to the export folder
};

struct Plan {
  std::vector<PlannedStep> steps;     // in pipeline order
  std::vector<std::string> left_out;  // what is not computed, and why
  std::vector<std::string> files() const;  // every file the export writes, sorted
};

// The identifier POV-Ray files and declarations use for a name: letters and
// digits kept, everything else '_'.
std::string povray_identifier(const std::string& name);

// The grid (and file) names of the scene's volume looks, scalar then vector, in
// look order: the quantity (or hls_VECTOR), with _2, _3 ... for repeats.
std::vector<std::string> volume_look_names(const SceneSpec& spec);

// Names of the surface looks, in look order and unique in the scene: sections
// (their `name`, or section_x/_y/_z/_plane), arrows (arrows_x ...), line
// arrows (cones_SET), isosurfaces (their `name`, or iso_QUANTITY) and ribbons
// (ribbon_SET), with _2, _3 ... for repeats.
struct SurfaceLookNames {
  std::vector<std::string> sections, arrows, line_arrows, isosurfaces, ribbons;
};
SurfaceLookNames surface_look_names(const SceneSpec& spec);

// The optional grids a trace_volume look reads: trace_id2 for a 3D texture, the
// normal for a depth cue, speed for the speed window.
TraceVolumeGrids trace_volume_grids(const TraceVolumeLookSpec& look);

Plan plan_scene(const SceneSpec& spec);
std::string format_plan(const Plan& plan);

}  // namespace flowscene

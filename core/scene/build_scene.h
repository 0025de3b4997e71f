// The plan, foundation subset: turns a SceneSpec into the artifacts its looks use.
//
// Only what some look needs is computed: streamline sets that no tube references
// are not traced, and the density volume exists only when a density look does.
#pragma once

#include "scene/scene_spec.h"
#include "trace/curve_set.h"
#include "util/progress.h"

#include <openvdb/openvdb.h>

#include <map>
#include <string>
#include <vector>

namespace flowscene {

struct BuiltTubes {
  std::string name;  // streamline set name
  CurveSet curves;
  std::vector<float> radius;  // per point, world units
  std::vector<Rgb> color;     // per point, linear RGB
  TraceStats stats;
};

struct BuiltScene {
  Bounds3 bounds;
  std::vector<BuiltTubes> tubes;
  openvdb::FloatGrid::Ptr density;  // null when no density look
  std::vector<std::pair<std::string, double>> stage_seconds;  // in pipeline order
};

BuiltScene build_scene(const SceneSpec& spec, const ProgressCallback& progress = {});

}  // namespace flowscene

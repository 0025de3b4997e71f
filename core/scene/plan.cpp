#include "scene/plan.h"

#include "shape/appearance_texture.h"
#include "util/errors.h"

#include <algorithm>
#include <cctype>
#include <map>
#include <set>
#include <sstream>

namespace flowscene {

std::string povray_identifier(const std::string& name) {
  std::string s;
  for (char ch : name) s += std::isalnum(static_cast<unsigned char>(ch)) ? ch : '_';
  return s;
}

namespace {
std::string join(const std::vector<std::string>& items, const std::string& sep) {
  std::string out;
  for (const auto& s : items) out += (out.empty() ? "" : sep) + s;
  return out;
}
}  // namespace

std::vector<std::string> volume_look_names(const SceneSpec& spec) {
  std::vector<std::string> names;
  auto unique = [&](const std::string& base) {
    std::string name = base;
    for (int n = 2; std::find(names.begin(), names.end(), name) != names.end() || (spec.density && name == "density");
         ++n)
      name = base + "_" + std::to_string(n);
    names.push_back(name);
  };
  for (const auto& look : spec.scalar_volumes) unique(look.quantity);
  for (const auto& look : spec.vector_volumes) unique("hls_" + look.vector);
  return names;
}

SurfaceLookNames surface_look_names(const SceneSpec& spec) {
  SurfaceLookNames out;
  std::vector<std::string> taken;
  auto unique = [&](std::string base) {
    std::string name = base;
    for (int n = 2; std::find(taken.begin(), taken.end(), name) != taken.end(); ++n) name = base + "_" + std::to_string(n);
    taken.push_back(name);
    return name;
  };
  auto plane_suffix = [](const PlaneSpec& p) { return p.axis < 0 ? std::string("plane") : std::string(1, char('x' + p.axis)); };
  for (const auto& s : spec.sections) out.sections.push_back(unique(s.name.empty() ? "section_" + plane_suffix(s.plane) : s.name));
  for (const auto& a : spec.arrows) out.arrows.push_back(unique(a.name.empty() ? "arrows_" + plane_suffix(a.plane) : a.name));
  for (const auto& l : spec.line_arrows) out.line_arrows.push_back(unique("cones_" + l.streamlines));
  for (const auto& i : spec.isosurfaces) out.isosurfaces.push_back(unique(i.name.empty() ? "iso_" + i.quantity : i.name));
  for (const auto& r : spec.ribbons) out.ribbons.push_back(unique("ribbon_" + r.streamlines));
  return out;
}

std::vector<std::string> Plan::files() const {
  std::set<std::string> all;
  for (const auto& s : steps) all.insert(s.files.begin(), s.files.end());
  return {all.begin(), all.end()};
}

TraceVolumeGrids trace_volume_grids(const TraceVolumeLookSpec& look) {
  TraceVolumeGrids which;
  which.trace_id2 = appearance_slices(look.appearance, look.appearance_slices) > 1;
  which.normal = look.cue != DepthCue::none;
  which.speed = look.speed_range.has_value();
  return which;
}

Plan plan_scene(const SceneSpec& spec) {
  Plan plan;
  // Which looks use which streamline set.
  std::vector<std::vector<std::string>> users(spec.streamlines.size());
  auto set_index = [&](const std::string& name) {
    for (std::size_t i = 0; i < spec.streamlines.size(); ++i)
      if (spec.streamlines[i].name == name) return i;
    return spec.streamlines.size();
  };
  for (std::size_t i = 0; i < spec.tubes.size(); ++i)
    if (auto s = set_index(spec.tubes[i].streamlines); s < users.size())
      users[s].push_back("tube of '" + spec.tubes[i].streamlines + "'");
  for (const auto& look : spec.scalar_volumes)
    if (!look.streamlines.empty())
      if (auto s = set_index(look.streamlines); s < users.size()) users[s].push_back(look.quantity + " volume");
  for (const auto& look : spec.line_arrows)
    if (auto s = set_index(look.streamlines); s < users.size()) users[s].push_back("line_arrows on '" + look.streamlines + "'");
  for (const auto& look : spec.trace_volumes)
    if (auto s = set_index(look.streamlines); s < users.size()) users[s].push_back("trace_volume " + look.name);
  for (const auto& look : spec.bundles)
    if (auto s = set_index(look.streamlines); s < users.size()) users[s].push_back("bundle of '" + look.streamlines + "'");
  for (const auto& look : spec.ribbons)
    if (auto s = set_index(look.streamlines); s < users.size()) users[s].push_back("ribbon of '" + look.streamlines + "'");

  plan.steps.push_back({"field", spec.field, {"every look"}, {}});
  for (std::size_t i = 0; i < spec.streamlines.size(); ++i) {
    const auto& set = spec.streamlines[i];
    if (users[i].empty()) {
      plan.left_out.push_back("streamlines." + set.name + ": not traced, no look uses it");
      continue;
    }
    std::ostringstream d;
    d << to_string(set.trace.integrator) << ", ";
    if (set.seeding.type == "evenly")
      d << "evenly spaced (Jobard-Lefer in 3D), d_sep " << set.seeding.d_sep;
    else
      d << set.seeding.count << " " << set.seeding.type << " seeds";
    d << ", max " << set.trace.max_steps << " steps";
    plan.steps.push_back({"streamlines." + set.name, d.str(), users[i], {}});
  }
  for (const auto& tube : spec.tubes) {
    const std::string id = povray_identifier(tube.streamlines);
    std::ostringstream d;
    d << "tubes of radius " << tube.radius << ", colour by " << tube.color_by;
    if (spec.simplify_pixels > 0) d << ", only the points the image needs (within " << spec.simplify_pixels << " px)";
    plan.steps.push_back({"curves " + tube.streamlines,
                          d.str(),
                          {"tube of '" + tube.streamlines + "'"},
                          {"curves/" + tube.streamlines + ".bin", "povray/curves_" + id + ".inc"}});
  }
  if (spec.density) {
    std::ostringstream d;
    d << "speed density, voxel " << spec.density->voxel_size << ", low " << spec.density->low;
    plan.steps.push_back({"volume density", d.str(), {"density_volume"}, {"volumes/density.vdb", "povray/density.df3"}});
  }
  const auto names = volume_look_names(spec);
  std::size_t n = 0;
  for (const auto& look : spec.scalar_volumes) {
    const std::string& name = names[n++];
    std::ostringstream d;
    d << look.quantity << ", voxel " << look.voxel_size << ", " << (look.colors.empty() ? look.colormap : "own colours")
      << ", only voxels that show";
    plan.steps.push_back({"volume " + name,
                          d.str(),
                          {"scalar_volume " + look.quantity},
                          {"volumes/" + name + ".vdb", "povray/" + povray_identifier(name) + ".df3"}});
    if (look.color_bar)
      plan.steps.push_back({"overlay colorbar_" + name, "colour bar with ticks and the title '" + look.title + "'",
                            {"scalar_volume " + look.quantity}, {"overlays/colorbar_" + name + ".png"}});
  }
  for (const auto& look : spec.vector_volumes) {
    const std::string& name = names[n++];
    const std::string id = povray_identifier(name);
    std::ostringstream d;
    d << look.vector << " as HLS colour (seed 002), voxel " << look.voxel_size;
    plan.steps.push_back({"volume " + name,
                          d.str(),
                          {"vector_volume " + look.vector},
                          {"volumes/" + name + ".vdb", "legend_" + name + ".png", "povray/" + id + ".df3",
                           "povray/" + id + "_r.df3", "povray/" + id + "_g.df3", "povray/" + id + "_b.df3"}});
  }
  for (const auto& look : spec.bundles) {
    const std::string name = "bundle_" + look.streamlines;
    std::ostringstream d;
    d << "satellite strips of thick lines of radius " << look.line.radius << " (a strip every " << look.line.mask_spacing
      << "), tubes of radius " << look.strip_radius << ", colour by " << look.color_by;
    plan.steps.push_back({"curves " + name, d.str(), {"bundle of '" + look.streamlines + "'"},
                          {"curves/" + name + ".bin", "povray/curves_" + povray_identifier(name) + ".inc"}});
  }
  for (const auto& look : spec.trace_volumes) {
    // The grids a look reads: the tuple and coverage always; the second identifier
    // for 3D textures, normals for a depth cue, speed for the speed transfer.
    const TraceVolumeGrids which = trace_volume_grids(look);
    const bool id2 = which.trace_id2, normal = which.normal, speed = which.speed;
    std::vector<std::string> grids{"trace_id", "trace_param", "alpha"};
    if (id2) grids.push_back("trace_id2");
    if (normal) grids.push_back("normal");
    if (speed) grids.push_back("speed");
    std::ostringstream d;
    d << "thick lines of radius " << look.line.radius << " voxelized at " << look.voxel_size << ", grids "
      << join(grids, ", ") << "; appearance " << look.appearance << ", depth cue " << to_string(look.cue);
    const std::string id = povray_identifier(look.name);
    std::vector<std::string> files{"volumes/" + look.name + ".vdb", "appearance/" + look.name + ".png",
                                   "volumes/" + look.name + "_tuples.exr"};
    if (normal) files.push_back("volumes/" + look.name + "_normals.exr");
    for (const char* g : {"trace_id", "trace_param", "alpha"}) files.push_back("povray/" + id + "_" + g + ".df3");
    if (id2) files.push_back("povray/" + id + "_trace_id2.df3");
    if (normal)
      for (const char* axis : {"x", "y", "z"}) files.push_back("povray/" + id + "_normal_" + axis + ".df3");
    if (speed) files.push_back("povray/" + id + "_speed.df3");
    plan.steps.push_back({"trace volume " + look.name, d.str(), {"trace_volume " + look.name}, files});
    if (!normal) plan.left_out.push_back("trace volume " + look.name + ": no normal grid, no depth cue reads it");
    if (!speed) plan.left_out.push_back("trace volume " + look.name + ": no speed grid, no speed transfer reads it");
    if (!id2) plan.left_out.push_back("trace volume " + look.name + ": no trace_id2 grid, the texture is 2D");
  }
  const SurfaceLookNames surface = surface_look_names(spec);
  auto curves_files = [](const std::string& name) {
    return std::vector<std::string>{"curves/" + name + ".bin", "povray/curves_" + povray_identifier(name) + ".inc"};
  };
  for (std::size_t i = 0; i < spec.sections.size(); ++i) {
    const auto& look = spec.sections[i];
    const std::string& name = surface.sections[i];
    const std::string id = povray_identifier(name);
    std::ostringstream d;
    d << look.quantity << " on a plane, " << look.resolution << " cells along its longer side, "
      << (look.coloring == "banded" ? std::to_string(look.bands) + " exact contour bands" : "smooth colour") << ", "
      << look.colormap;
    const std::string user = "section " + name;
    plan.steps.push_back({"mesh " + name, d.str(), {user}, {"meshes/" + name + ".bin", "povray/mesh_" + id + ".inc"}});
    if (look.contour_lines && look.bands > 1)
      plan.steps.push_back({"curves " + name + "_contours", "contour lines at the band edges", {user}, curves_files(name + "_contours")});
    if (look.outline) plan.steps.push_back({"curves " + name + "_outline", "the section's outline", {user}, curves_files(name + "_outline")});
    if (look.color_bar)
      plan.steps.push_back({"overlay colorbar_" + name, "colour bar with ticks and the title '" + look.title + "'", {user},
                            {"overlays/colorbar_" + name + ".png"}});
  }
  auto glyph_step = [&](const std::string& name, const std::string& detail, const std::string& user) {
    const std::string id = povray_identifier(name);
    plan.steps.push_back({"glyphs " + name, detail, {user},
                          {"glyphs/" + name + ".bin", "glyphs/" + name + "_shape.bin", "povray/glyphs_" + id + ".inc"}});
  };
  for (std::size_t i = 0; i < spec.arrows.size(); ++i) {
    const auto& look = spec.arrows[i];
    glyph_step(surface.arrows[i],
               std::to_string(look.nu) + " x " + std::to_string(look.nv) + " arrows on a plane, one shape instanced",
               "arrows " + surface.arrows[i]);
  }
  for (std::size_t i = 0; i < spec.line_arrows.size(); ++i)
    glyph_step(surface.line_arrows[i], "cones every " + std::to_string(spec.line_arrows[i].spacing) + " of arc length",
               "line_arrows on '" + spec.line_arrows[i].streamlines + "'");
  for (std::size_t i = 0; i < spec.isosurfaces.size(); ++i) {
    const auto& look = spec.isosurfaces[i];
    const std::string& name = surface.isosurfaces[i];
    std::ostringstream d;
    d << look.quantity << " = ";
    if (look.level) d << *look.level;
    else d << "min + " << *look.level_fraction << " (max - min)";
    d << ", voxel " << look.voxel_size << ", only the voxels within two of its inside";
    plan.steps.push_back({"isosurface " + name, d.str(), {"isosurface " + name},
                          {"isosurfaces/" + name + ".vdb", "povray/isosurface_" + povray_identifier(name) + ".df3"}});
  }
  for (std::size_t i = 0; i < spec.ribbons.size(); ++i) {
    const auto& look = spec.ribbons[i];
    const std::string& name = surface.ribbons[i];
    std::ostringstream d;
    d << "stream ribbons of width " << look.width << (look.twist ? ", twisting with the streamwise vorticity" : ", untwisted")
      << ", colour by " << look.color_by;
    plan.steps.push_back({"mesh " + name, d.str(), {"ribbon of '" + look.streamlines + "'"},
                          {"meshes/" + name + ".bin", "povray/mesh_" + povray_identifier(name) + ".inc"}});
  }
  if (spec.box) plan.steps.push_back({"curves box", "the domain's 12 edges", {"box"}, curves_files("box")});

  plan.steps.push_back({"scene", "manifest and POV-Ray scene", {"every renderer"},
                        {"manifest.json", "povray/scene.pov", "povray/flowscene.inc"}});

  const bool any_volume =
      spec.density || !spec.scalar_volumes.empty() || !spec.vector_volumes.empty() || !spec.trace_volumes.empty() ||
      !spec.isosurfaces.empty();
  plan.left_out.push_back(std::string("velocity grid: not written, ") +
                          (any_volume ? "volume and isosurface looks store only their own quantity" : "no look samples it"));
  if (spec.render.validation) plan.left_out.push_back("shading normals and lights: validation mode draws emission only");
  // Two artifacts with one file (a trace volume named after the density volume,
  // a streamline set named box): the second would overwrite the first.
  std::map<std::string, const PlannedStep*> writer;
  auto named = [](const PlannedStep& step) {
    std::string looks;
    for (const std::string& u : step.used_by) looks += (looks.empty() ? "" : ", ") + u;
    return step.artifact + " (for " + looks + ")";
  };
  for (const PlannedStep& step : plan.steps)
    for (const std::string& f : step.files)
      if (auto [at, fresh] = writer.emplace(f, &step); !fresh && at->second != &step)
        throw UsageError("scene '" + spec.name + "': " + named(*at->second) + " and " + named(step) +
                         " would both write " + f + "; rename one");
  return plan;
}

std::string format_plan(const Plan& plan) {
  std::ostringstream s;
  s << "computed and written:\n";
  for (const auto& step : plan.steps) {
    s << "  " << step.artifact << ": " << step.detail << "\n      for " << join(step.used_by, ", ") << "\n";
    if (!step.files.empty()) s << "      writes " << join(step.files, ", ") << "\n";
  }
  s << "left out:\n";
  for (const auto& l : plan.left_out) s << "  " << l << "\n";
  return s.str();
}

}  // namespace flowscene

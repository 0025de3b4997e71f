#include "scene/scene_spec.h"

#include "shape/appearance_texture.h"

#include "field/builtin_fields.h"
#include "field/derived_quantities.h"
#include "field/field_spec.h"
#include "shape/colormap.h"
#include "util/errors.h"

#include <toml++/toml.h>

#include <algorithm>
#include <cctype>
#include <cmath>
#include <fstream>
#include <numbers>
#include <set>
#include <sstream>

namespace flowscene {

namespace {

// A number node's value (callers have checked it is a number). toml++'s
// value<double>() gives nothing for integers beyond 2^53, which are numbers too.
double number_of(const toml::node& n) {
  if (auto i = n.as_integer()) return double(i->get());
  return n.as_floating_point()->get();
}

// Levenshtein distance, for "did you mean" suggestions on typos.
std::size_t edit_distance(const std::string& a, const std::string& b) {
  std::vector<std::size_t> row(b.size() + 1);
  for (std::size_t j = 0; j <= b.size(); ++j) row[j] = j;
  for (std::size_t i = 1; i <= a.size(); ++i) {
    std::size_t diag = row[0];
    row[0] = i;
    for (std::size_t j = 1; j <= b.size(); ++j) {
      std::size_t up = row[j];
      row[j] = std::min({row[j] + 1, row[j - 1] + 1, diag + (a[i - 1] == b[j - 1] ? 0 : 1)});
      diag = up;
    }
  }
  return row[b.size()];
}

class SceneReader {
 public:
  explicit SceneReader(std::string source) : source_(std::move(source)) {}

  [[noreturn]] void fail(const toml::node& node, const std::string& key, const std::string& problem) const {
    const auto& where = node.source().begin;
    throw InputError(source_, "line " + std::to_string(where.line) + ", key '" + key + "'", problem);
  }

  // Every key of `table` must be one of `allowed`; otherwise fail with a suggestion.
  void check_keys(const toml::table& table, const std::string& path, std::initializer_list<const char*> allowed) const {
    for (const auto& [k, node] : table) {
      std::string key(k.str());
      bool ok = std::any_of(allowed.begin(), allowed.end(), [&](const char* a) { return key == a; });
      if (ok) continue;
      std::string best;
      std::size_t best_d = 1000;
      for (const char* a : allowed)
        if (auto d = edit_distance(key, a); d < best_d) best_d = d, best = a;
      std::string hint = best_d <= 3 ? " (did you mean '" + best + "'?)" : "";
      const auto& where = k.source().begin;
      throw InputError(source_, "line " + std::to_string(where.line) + ", key '" + path + key + "'",
                       "unknown key" + hint);
    }
  }

  const toml::table& table(const toml::node& node, const std::string& key) const {
    if (!node.is_table()) fail(node, key, "expected a table");
    return *node.as_table();
  }

  double number(const toml::table& t, const std::string& key, double fallback, const std::string& path,
                double lo = -1e300, double hi = 1e300) const {
    const toml::node* n = t.get(key);
    if (!n) return fallback;
    double v;
    if (auto i = n->as_integer()) v = double(i->get());
    else if (auto f = n->as_floating_point()) v = f->get();
    else fail(*n, path + key, "expected a number");
    if (!(v >= lo && v <= hi))
      fail(*n, path + key, "must be within [" + format(lo) + ", " + format(hi) + "], got " + format(v));
    return v;
  }

  std::string string(const toml::table& t, const std::string& key, const std::string& fallback,
                     const std::string& path, std::initializer_list<const char*> choices = {}) const {
    const toml::node* n = t.get(key);
    if (!n) return fallback;
    auto s = n->as_string();
    if (!s) fail(*n, path + key, "expected a string");
    std::string v = s->get();
    if (choices.size() && std::none_of(choices.begin(), choices.end(), [&](const char* c) { return v == c; })) {
      std::string list;
      for (const char* c : choices) list += (list.empty() ? "" : ", ") + std::string(c);
      fail(*n, path + key, "'" + v + "' is not one of " + list);
    }
    return v;
  }

  // A set's or a look's name: it becomes part of the exported files' names, so
  // it may hold only letters, digits, '_' and '-' (no '/' or '..' to leave the
  // output folder), 1 to 64 of them.
  std::string name(const toml::node& n, const std::string& text, const std::string& where) const {
    const bool ok = !text.empty() && text.size() <= 64 && std::all_of(text.begin(), text.end(), [](char c) {
      return std::isalnum(static_cast<unsigned char>(c)) || c == '_' || c == '-';
    });
    if (!ok) fail(n, where, "name '" + text + "' must be 1 to 64 letters, digits, '_' or '-' (it names files)");
    return text;
  }
  std::string name(const toml::table& t, const std::string& fallback, const std::string& path) const {
    const std::string v = string(t, "name", fallback, path);
    if (const toml::node* n = t.get("name")) return name(*n, v, path + "name");
    return v;
  }

  bool boolean(const toml::table& t, const std::string& key, bool fallback, const std::string& path) const {
    const toml::node* n = t.get(key);
    if (!n) return fallback;
    auto b = n->as_boolean();
    if (!b) fail(*n, path + key, "expected true or false");
    return b->get();
  }

  std::array<double, 3> triple(const toml::table& t, const std::string& key, std::array<double, 3> fallback,
                               const std::string& path) const {
    const toml::node* n = t.get(key);
    if (!n) return fallback;
    auto a = n->as_array();
    if (!a || a->size() != 3) fail(*n, path + key, "expected an array of 3 numbers");
    std::array<double, 3> out{};
    for (std::size_t i = 0; i < 3; ++i) {
      const toml::node& e = *a->get(i);
      if (auto iv = e.as_integer()) out[i] = double(iv->get());
      else if (auto fv = e.as_floating_point()) out[i] = fv->get();
      else fail(*n, path + key, "expected an array of 3 numbers");
      if (!std::isfinite(out[i])) fail(*n, path + key, "values must be finite");
    }
    return out;
  }
  Point3 point(const toml::table& t, const std::string& key, Point3 fallback, const std::string& path) const {
    auto v = triple(t, key, {fallback.x, fallback.y, fallback.z}, path);
    return {v[0], v[1], v[2]};
  }
  // A direction: any finite nonzero triple. One whose length would overflow or
  // underflow ([1e200, 1e200, 1e200] normalized to zero) is scaled so that its
  // largest component is 1 in magnitude; it points the same way.
  Vec3 direction(const toml::table& t, const std::string& key, Vec3 fallback, const std::string& path) const {
    if (!t.get(key)) return fallback;
    const auto v = triple(t, key, {fallback.x, fallback.y, fallback.z}, path);
    const double largest = std::max({std::fabs(v[0]), std::fabs(v[1]), std::fabs(v[2])});
    if (!(largest > 0)) fail(*t.get(key), path + key, "must not be zero");
    return Vec3{v[0], v[1], v[2]} / (needs_rescaling(largest) ? largest : 1.0);
  }
  // Is a vector whose largest component has this magnitude too large or too
  // small for its squared length to be a normal double?
  static bool needs_rescaling(double largest) { return !(largest > 1e-100 && largest < 1e100); }
  // A world position the renderers can start rays from (manifest.h, max_camera_coordinate).
  Point3 camera_point(const toml::table& t, const std::string& key, Point3 fallback, const std::string& path) const {
    const Point3 p = point(t, key, fallback, path);
    for (int a = 0; a < 3; ++a)
      if (!(std::fabs(p[a]) <= max_camera_coordinate))
        fail(*t.get(key), path + key, "coordinates must lie within +-1e15");  // max_camera_coordinate
    return p;
  }

 private:
  static std::string format(double v) {
    std::ostringstream s;
    s << v;
    return s.str();
  }
  std::string source_;
};

// A `colormap` key: one of the named maps (shape/colormap.h).
std::string colormap_key(const SceneReader& r, const toml::table& t, const std::string& fallback,
                         const std::string& path) {
  const std::string name = r.string(t, "colormap", fallback, path);
  const auto& names = colormap_names();
  if (std::find(names.begin(), names.end(), name) == names.end()) {
    std::string list;
    for (const auto& n : names) list += (list.empty() ? "" : ", ") + n;
    r.fail(*t.get("colormap"), path + "colormap", "'" + name + "' is not one of " + list);
  }
  return name;
}

// Opacity points [[t, o], ...]: 2 to 16 of them, t increasing, both in [0, 1].
std::vector<std::array<double, 2>> parse_opacity(const SceneReader& r, const toml::node& n, const std::string& path) {
  std::vector<std::array<double, 2>> out;
  auto a = n.as_array();
  if (!a || a->size() < 2 || a->size() > 16) r.fail(n, path + "opacity", "expected 2 to 16 [t, opacity] points");
  for (const auto& pt : *a) {
    auto p = pt.as_array();
    if (!p || p->size() != 2 || !p->get(0)->is_number() || !p->get(1)->is_number())
      r.fail(n, path + "opacity", "expected [t, opacity] pairs");
    std::array<double, 2> point{number_of(*p->get(0)), number_of(*p->get(1))};
    if (!(point[0] >= 0 && point[0] <= 1 && point[1] >= 0 && point[1] <= 1))
      r.fail(n, path + "opacity", "t and opacity must lie in [0, 1]");
    if (!out.empty() && !(point[0] > out.back()[0])) r.fail(n, path + "opacity", "t must increase from point to point");
    out.push_back(point);
  }
  return out;
}

VectorVolumeLookSpec parse_vector_volume(const SceneReader& r, const toml::table& t, const std::string& path) {
  r.check_keys(t, path, {"type", "vector", "axis", "voxel_size", "max_magnitude", "opacity", "emission", "absorption",
                         "step_voxels"});
  VectorVolumeLookSpec v;
  v.vector = r.string(t, "vector", v.vector, path, {"velocity", "perturbation_velocity", "vorticity"});
  if (t.get("axis")) {
    v.axis = r.direction(t, "axis", {0, 0, 1}, path);
  }
  v.voxel_size = r.number(t, "voxel_size", v.voxel_size, path, 1e-9, 1e9);
  if (t.get("max_magnitude")) v.max_magnitude = r.number(t, "max_magnitude", 1, path, 1e-30, 1e30);
  if (const toml::node* n = t.get("opacity")) v.opacity = parse_opacity(r, *n, path);
  v.emission = r.number(t, "emission", v.emission, path, 0, 1e6);
  v.absorption = r.number(t, "absorption", v.absorption, path, 0, 1e6);
  v.step_voxels = r.number(t, "step_voxels", v.step_voxels, path, min_step_voxels, max_step_voxels);
  return v;
}

// The plane keys shared by section and arrows looks.
PlaneSpec parse_plane(const SceneReader& r, const toml::table& t, const std::string& path) {
  PlaneSpec p;
  const bool general = t.get("normal") || t.get("origin");
  if (general && (t.get("axis") || t.get("position")))
    r.fail(*t.get(t.get("axis") ? "axis" : "position"), path + (t.get("axis") ? "axis" : "position"),
           "give either axis and position or origin and normal");
  if (general) {
    p.axis = -1;
    p.origin = r.point(t, "origin", p.origin, path);
    p.normal = normalize(r.direction(t, "normal", {0, 0, 1}, path));
    if (!t.get("origin")) r.fail(t, path + "origin", "a plane with a normal needs an origin");
  } else {
    const std::string axis = r.string(t, "axis", "z", path, {"x", "y", "z"});
    p.axis = axis[0] - 'x';
    if (t.get("position")) p.position = r.number(t, "position", 0, path);
  }
  p.animate = r.boolean(t, "animate", false, path);
  return p;
}

std::vector<double> parse_numbers(const SceneReader& r, const toml::node& n, const std::string& key,
                                  std::size_t max_count) {
  std::vector<double> out;
  auto a = n.as_array();
  if (!a || a->empty() || a->size() > max_count)
    r.fail(n, key, "expected an array of 1 to " + std::to_string(max_count) + " numbers");
  for (const auto& e : *a) {
    if (!e.is_number()) r.fail(n, key, "expected numbers");
    const double v = number_of(e);
    if (!std::isfinite(v)) r.fail(n, key, "values must be finite");
    if (!out.empty() && !(v > out.back())) r.fail(n, key, "values must increase");
    out.push_back(v);
  }
  return out;
}

// A look's `streamlines` key: the name of one of the scene's sets, else an error
// at the key (or the look, when the key is missing).
std::string streamline_set_key(const SceneReader& r, const toml::table& t, const std::string& path,
                               const std::vector<StreamlineSetSpec>& sets) {
  std::string name = r.string(t, "streamlines", "", path);
  if (!std::any_of(sets.begin(), sets.end(), [&](const auto& set) { return set.name == name; }))
    r.fail(t.get("streamlines") ? *t.get("streamlines") : static_cast<const toml::node&>(t), path + "streamlines",
           "no streamline set named '" + name + "'");
  return name;
}

TraceVolumeLookSpec parse_trace_volume(const SceneReader& r, const toml::table& t, const std::string& path,
                                       const std::vector<StreamlineSetSpec>& sets) {
  r.check_keys(t, path, {"type", "name", "streamlines", "voxel_size", "radius", "segment_length", "edge", "end_fade",
                         "stripes", "stripe_fill", "id_hash", "rng_seed", "normal", "appearance", "appearance_slices",
                         "appearance_size", "depth_cue", "k_diffuse", "specular", "shininess", "silhouette_power",
                         "silhouette_color", "warm", "cool", "speed_range", "clip_planes", "emission", "absorption",
                         "step_voxels", "param_shift", "animate"});
  TraceVolumeLookSpec v;
  v.streamlines = streamline_set_key(r, t, path, sets);
  v.name = r.name(t, "trace_" + v.streamlines, path);
  v.voxel_size = r.number(t, "voxel_size", v.voxel_size, path, 1e-9, 1e9);
  ThickLineParams& l = v.line;
  l.radius = r.number(t, "radius", 1.5 * v.voxel_size, path, 1e-9, 1e9);
  // The voxelizer works in voxels (volume/trace_volume.h): a line a millionth of
  // a voxel thick covers nothing.
  if (!(l.radius > 1e-6 * v.voxel_size))
    r.fail(t.get("radius") ? *t.get("radius") : t, path + "radius", "must be more than a millionth of voxel_size");
  l.segment_length = r.number(t, "segment_length", l.segment_length, path, 1e-9, 1e9);
  l.edge = r.number(t, "edge", l.edge, path, 0, 1);
  l.end_fade = r.number(t, "end_fade", l.end_fade, path, 0, 1e9);
  l.stripes = int(r.number(t, "stripes", l.stripes, path, 1, 256));
  l.stripe_fill = r.number(t, "stripe_fill", l.stripe_fill, path, 0.01, 1);
  l.hash = parse_stripe_hash(r.string(t, "id_hash", "random", path, {"random", "index", "seed_position", "speed"}));
  l.rng_seed = std::uint64_t(r.number(t, "rng_seed", 1, path, 0, 9e15));
  l.normal = r.string(t, "normal", "mask", path, {"mask", "light_tangent"}) == "mask" ? NormalMode::mask
                                                                                       : NormalMode::light_tangent;
  v.appearance = r.string(t, "appearance", v.appearance, path);
  v.appearance_slices = int(r.number(t, "appearance_slices", 1, path, 1, 256));
  v.appearance_size = int(r.number(t, "appearance_size", v.appearance_size, path, 16, 4096));
  const std::string cue = r.string(t, "depth_cue", "none", path, {"none", "lighting", "silhouette", "tone"});
  parse_depth_cue(cue, v.cue);  // one of the names just checked
  v.k_diffuse = r.number(t, "k_diffuse", v.k_diffuse, path, 0, 100);
  v.specular = r.triple(t, "specular", v.specular, path);
  v.shininess = r.number(t, "shininess", v.shininess, path, 0, 10000);
  v.silhouette_power = r.number(t, "silhouette_power", v.silhouette_power, path, 0, 1000);
  v.silhouette_color = r.triple(t, "silhouette_color", v.silhouette_color, path);
  v.warm = r.triple(t, "warm", v.warm, path);
  v.cool = r.triple(t, "cool", v.cool, path);
  if (const toml::node* n = t.get("speed_range")) {
    const auto range = parse_numbers(r, *n, path + "speed_range", 2);
    if (range.size() != 2 || range[0] < 0) r.fail(*n, path + "speed_range", "expected [low, high], fractions of the maximum speed");
    v.speed_range = std::array<double, 2>{range[0], range[1]};
  }
  if (const toml::node* n = t.get("clip_planes")) {
    auto a = n->as_array();
    if (!a || a->size() > 6) r.fail(*n, path + "clip_planes", "expected up to 6 planes [a, b, c, d]");
    for (const auto& e : *a) {
      auto plane = e.as_array();
      if (!plane || plane->size() != 4) r.fail(*n, path + "clip_planes", "expected [a, b, c, d] per plane");
      std::array<double, 4> c{};
      for (std::size_t k = 0; k < 4; ++k) {
        if (!plane->get(k)->is_number()) r.fail(*n, path + "clip_planes", "expected numbers");
        c[k] = number_of(*plane->get(k));
        if (!std::isfinite(c[k])) r.fail(*n, path + "clip_planes", "values must be finite");
      }
      // A normal whose length would overflow or underflow: the same plane with
      // the normal's largest component 1 in magnitude; d must stay finite.
      const double largest = std::max({std::fabs(c[0]), std::fabs(c[1]), std::fabs(c[2])});
      if (!(largest > 0)) r.fail(*n, path + "clip_planes", "a plane's normal (a, b, c) must not be zero");
      if (SceneReader::needs_rescaling(largest))
        for (double& coefficient : c) coefficient /= largest;
      if (!std::isfinite(c[3])) r.fail(*n, path + "clip_planes", "the plane's distance d is too large for its normal");
      v.clip_planes.push_back(c);
    }
  }
  v.emission = r.number(t, "emission", v.emission, path, 0, 1e6);
  v.absorption = r.number(t, "absorption", v.absorption, path, 0, 1e6);
  v.step_voxels = r.number(t, "step_voxels", v.step_voxels, path, min_step_voxels, max_step_voxels);
  v.param_shift = r.number(t, "param_shift", v.param_shift, path, -1e6, 1e6);
  v.animate = r.boolean(t, "animate", false, path);
  return v;
}

IsosurfaceLookSpec parse_isosurface(const SceneReader& r, const toml::table& t, const std::string& path) {
  r.check_keys(t, path, {"type", "name", "quantity", "level", "level_fraction", "voxel_size", "color", "specular",
                         "shininess", "step_voxels"});
  IsosurfaceLookSpec v;
  v.name = r.name(t, "", path);
  v.quantity = r.string(t, "quantity", v.quantity, path);
  try {
    parse_quantity(v.quantity);
  } catch (const UsageError& e) {
    r.fail(*t.get("quantity"), path + "quantity", e.what());
  }
  if (t.get("level") && t.get("level_fraction"))
    r.fail(*t.get("level_fraction"), path + "level_fraction", "give either level or level_fraction");
  if (t.get("level")) v.level = r.number(t, "level", 0, path, -1e30, 1e30);
  else v.level_fraction = r.number(t, "level_fraction", 0.5, path, 1e-6, 1 - 1e-6);
  v.voxel_size = r.number(t, "voxel_size", v.voxel_size, path, 1e-9, 1e9);
  v.color = r.triple(t, "color", v.color, path);
  v.specular = r.number(t, "specular", v.specular, path, 0, 10);
  v.shininess = r.number(t, "shininess", v.shininess, path, 1, 10000);
  v.step_voxels = r.number(t, "step_voxels", v.step_voxels, path, min_step_voxels, max_step_voxels);
  return v;
}

SectionLookSpec parse_section(const SceneReader& r, const toml::table& t, const std::string& path) {
  r.check_keys(t, path, {"type", "name", "axis", "position", "origin", "normal", "animate", "quantity", "colormap",
                         "coloring", "bands", "levels", "range", "resolution", "contour_lines", "line_radius",
                         "line_color", "outline", "outline_color", "color_bar", "title"});
  SectionLookSpec v;
  v.name = r.name(t, "", path);
  v.plane = parse_plane(r, t, path);
  v.quantity = r.string(t, "quantity", v.quantity, path);
  try {
    parse_quantity(v.quantity);
  } catch (const UsageError& e) {
    r.fail(*t.get("quantity"), path + "quantity", e.what());
  }
  v.colormap = colormap_key(r, t, v.colormap, path);
  v.coloring = r.string(t, "coloring", v.coloring, path, {"banded", "smooth"});
  v.bands = int(r.number(t, "bands", v.bands, path, 1, 64));
  if (const toml::node* n = t.get("levels")) {
    v.levels = parse_numbers(r, *n, path + "levels", 63);
    v.bands = int(v.levels.size()) + 1;
  }
  if (const toml::node* n = t.get("range")) {
    auto range = parse_numbers(r, *n, path + "range", 2);
    if (range.size() != 2) r.fail(*n, path + "range", "expected [min, max]");
    v.range = std::array<double, 2>{range[0], range[1]};
  }
  v.resolution = int(r.number(t, "resolution", v.resolution, path, 2, 4096));
  v.contour_lines = r.boolean(t, "contour_lines", v.contour_lines, path);
  v.line_radius = r.number(t, "line_radius", v.line_radius, path, 1e-9, 1e9);
  v.line_color = r.triple(t, "line_color", v.line_color, path);
  v.outline = r.boolean(t, "outline", v.outline, path);
  v.outline_color = r.triple(t, "outline_color", v.outline_color, path);
  v.color_bar = r.boolean(t, "color_bar", v.color_bar, path);
  v.title = r.string(t, "title", v.quantity, path);
  return v;
}

ArrowsLookSpec parse_arrows(const SceneReader& r, const toml::table& t, const std::string& path) {
  r.check_keys(t, path, {"type", "name", "axis", "position", "origin", "normal", "animate", "counts", "scale",
                         "max_length", "color_by", "colormap", "color", "sides"});
  ArrowsLookSpec v;
  v.name = r.name(t, "", path);
  v.plane = parse_plane(r, t, path);
  if (const toml::node* n = t.get("counts")) {
    auto a = n->as_array();
    if (!a || a->size() != 2 || !a->get(0)->is_integer() || !a->get(1)->is_integer())
      r.fail(*n, path + "counts", "expected [arrows along u, arrows along v]");
    v.nu = int(a->get(0)->value<long long>().value()), v.nv = int(a->get(1)->value<long long>().value());
    if (v.nu < 2 || v.nv < 2 || v.nu > 1000 || v.nv > 1000)
      r.fail(*n, path + "counts", "needs 2 to 1000 arrows per direction (seed 001: at least 2)");
  }
  v.scale = r.number(t, "scale", v.scale, path, 0, 1e30);
  v.max_length = r.number(t, "max_length", v.max_length, path, 0, 1e30);
  v.color_by = r.string(t, "color_by", v.color_by, path, {"magnitude", "constant"});
  v.colormap = colormap_key(r, t, v.colormap, path);
  v.color = r.triple(t, "color", v.color, path);
  v.sides = int(r.number(t, "sides", v.sides, path, 3, 64));
  return v;
}

ScalarVolumeLookSpec parse_scalar_volume(const SceneReader& r, const toml::table& t, const std::string& path,
                                         const std::vector<StreamlineSetSpec>& sets) {
  r.check_keys(t, path, {"type", "quantity", "streamlines", "radius", "voxel_size", "colormap", "colors", "range",
                         "opacity", "emission", "absorption", "step_voxels", "half_float", "attenuation", "lic_length",
                         "lic_kernel", "lic_noise", "lic_mask", "color_bar", "title"});
  ScalarVolumeLookSpec v;
  v.quantity = r.string(t, "quantity", v.quantity, path);
  const bool from_lines = v.quantity == "line_density" || v.quantity == "tube_occupancy";
  if (v.quantity != "lic" && !from_lines) {
    try {
      parse_quantity(v.quantity);
    } catch (const UsageError& e) {
      r.fail(*t.get("quantity"), path + "quantity", std::string(e.what()) + ", lic, line_density or tube_occupancy");
    }
  }
  if (from_lines) {
    v.streamlines = streamline_set_key(r, t, path, sets);
    v.radius = r.number(t, "radius", v.radius, path, 1e-9, 1e9);
  }
  v.voxel_size = r.number(t, "voxel_size", v.voxel_size, path, 1e-9, 1e9);
  v.colormap = colormap_key(r, t, v.colormap, path);
  if (const toml::node* n = t.get("range")) {
    auto a = n->as_array();
    if (!a || a->size() != 2 || !a->get(0)->is_number() || !a->get(1)->is_number())
      r.fail(*n, path + "range", "expected [min, max]");
    std::array<double, 2> range{number_of(*a->get(0)), number_of(*a->get(1))};
    if (!(range[1] > range[0]) || !std::isfinite(range[0]) || !std::isfinite(range[1]))
      r.fail(*n, path + "range", "expected finite [min, max] with max > min");
    v.range = range;
  }
  if (const toml::node* n = t.get("opacity")) v.opacity = parse_opacity(r, *n, path);
  if (const toml::node* n = t.get("colors")) {
    auto a = n->as_array();
    if (!a || a->size() < 2 || a->size() > 16) r.fail(*n, path + "colors", "expected 2 to 16 [t, r, g, b] points");
    for (const auto& pt : *a) {
      auto p = pt.as_array();
      if (!p || p->size() != 4) r.fail(*n, path + "colors", "expected [t, r, g, b] points");
      std::array<double, 4> c{};
      for (std::size_t k = 0; k < 4; ++k) {
        if (!p->get(k)->is_number()) r.fail(*n, path + "colors", "expected [t, r, g, b] numbers");
        c[k] = number_of(*p->get(k));
        if (!(c[k] >= 0 && c[k] <= (k == 0 ? 1.0 : 1e3))) r.fail(*n, path + "colors", "t in [0, 1], colours >= 0");
      }
      if (!v.colors.empty() && !(c[0] > v.colors.back()[0])) r.fail(*n, path + "colors", "t must increase");
      v.colors.push_back(c);
    }
  }
  v.emission = r.number(t, "emission", v.emission, path, 0, 1e6);
  v.absorption = r.number(t, "absorption", v.absorption, path, 0, 1e6);
  v.step_voxels = r.number(t, "step_voxels", v.step_voxels, path, min_step_voxels, max_step_voxels);
  v.half_float = r.boolean(t, "half_float", v.half_float, path);
  v.attenuation = r.string(t, "attenuation", v.attenuation, path, {"exponential", "per_cell"});
  v.lic_length = r.number(t, "lic_length", v.lic_length, path, 0.5, 10000);
  v.lic_kernel = r.string(t, "lic_kernel", v.lic_kernel, path, {"box", "hann"});
  v.lic_noise = r.string(t, "lic_noise", v.lic_noise, path, {"white", "sparse", "multi_frequency"});
  v.lic_mask = r.number(t, "lic_mask", v.lic_mask, path, -1, 1);
  v.color_bar = r.boolean(t, "color_bar", v.color_bar, path);
  v.title = r.string(t, "title", v.quantity, path);
  return v;
}

}  // namespace

namespace {

// Picture sizes by name: 16:9 video, and A4 / A5 landscape at 300 dpi.
std::pair<int, int> resolution_preset(const std::string& name) {
  if (name == "720p") return {1280, 720};
  if (name == "1080p") return {1920, 1080};
  if (name == "1440p") return {2560, 1440};
  if (name == "4k") return {3840, 2160};
  if (name == "a4_300dpi") return {3508, 2480};
  return {2480, 1748};  // a5_300dpi
}

// A studio's three lights, placed from the camera (the camera block is read first):
// the key above and left of the camera with soft shadows, a weak broad fill from
// the right, and a rim light from behind and above that outlines the silhouettes.
// Intensities are fractions of the given light's; directions are where light travels.
std::vector<LightDesc> three_point_lights(const CameraDesc& camera, const LightDesc& key_light) {
  const Vec3 f = normalize(camera.look_at - camera.position), r = normalize(cross(f, camera.up)), u = cross(r, f);
  auto light = [&](Vec3 towards_light, double fraction, double angle) {
    LightDesc l = key_light;
    l.direction = -normalize(towards_light);
    l.intensity = key_light.intensity * fraction;
    l.angle_deg = angle;
    return l;
  };
  return {light(-f - r * 0.8 + u * 0.9, 1.0, 6.0),    // key
          light(-f + r * 1.0 + u * 0.2, 0.3, 20.0),   // fill
          light(f + u * 0.8 + r * 0.3, 0.5, 3.0)};    // rim
}

}  // namespace

SceneSpec parse_scene(const std::string& text, const std::string& source) {
  toml::table root;
  try {
    root = toml::parse(text, source);
  } catch (const toml::parse_error& e) {
    throw InputError(source, "line " + std::to_string(e.source().begin.line), std::string(e.description()));
  }
  SceneReader r(source);
  r.check_keys(root, "", {"name", "field", "streamlines", "looks", "camera", "light", "render", "style"});

  SceneSpec s;
  s.name = r.string(root, "name", s.name, "");
  s.field = r.string(root, "field", s.field, "");
  if (const toml::node* n = root.get("field")) {
    // The spec's form and a built-in's options are checked here, where the
    // message can name this file and line; a field file is read when the scene is built.
    try {
      const FieldSpec f = parse_field_spec(s.field);
      if (f.builtin) check_builtin_field(f.name, f.options);
    } catch (const UsageError& e) {
      r.fail(*n, "field", e.what());
    }
  }

  if (const toml::node* n = root.get("streamlines")) {
    for (const auto& [k, node] : r.table(*n, "streamlines")) {
      std::string path = "streamlines." + std::string(k.str()) + ".";
      const auto& t = r.table(node, path);
      r.check_keys(t, path, {"seeding", "count", "rng_seed", "box_min", "box_max", "rake_a", "rake_b", "integrator",
                             "direction", "step", "rtol", "atol", "max_steps", "max_length", "min_speed", "d_sep",
                             "d_test_ratio", "max_lines"});
      StreamlineSetSpec set;
      set.name = r.name(node, std::string(k.str()), "streamlines." + std::string(k.str()));
      set.seeding.type = r.string(t, "seeding", "random", path, {"random", "rake", "evenly"});
      set.seeding.count = int(r.number(t, "count", 32, path, 1, 1e7));
      set.seeding.rng_seed = std::uint64_t(r.number(t, "rng_seed", 1, path, 0, 9e15));
      set.seeding.box.min = r.point(t, "box_min", set.seeding.box.min, path);
      set.seeding.box.max = r.point(t, "box_max", set.seeding.box.max, path);
      set.seeding.a = r.point(t, "rake_a", set.seeding.a, path);
      set.seeding.b = r.point(t, "rake_b", set.seeding.b, path);
      set.seeding.d_sep = r.number(t, "d_sep", set.seeding.d_sep, path, 1e-9, 1e9);
      set.seeding.d_test_ratio = r.number(t, "d_test_ratio", set.seeding.d_test_ratio, path, 0.01, 1);
      set.seeding.max_lines = int(r.number(t, "max_lines", set.seeding.max_lines, path, 1, 1e7));
      set.trace.integrator =
          parse_integrator(r.string(t, "integrator", "rk4", path, {"euler", "rk4", "dopri5", "cellface"}));
      const std::string direction = r.string(t, "direction", "forward", path, {"forward", "backward", "both"});
      set.trace.direction = direction == "both"       ? TraceDirection::both
                            : direction == "backward" ? TraceDirection::backward
                                                      : TraceDirection::forward;
      set.trace.step = r.number(t, "step", set.trace.step, path, 1e-12, 1e12);
      set.trace.rtol = r.number(t, "rtol", set.trace.rtol, path, 1e-14, 0.5);
      set.trace.atol = r.number(t, "atol", set.trace.atol, path, 0, 1e6);
      set.trace.max_steps = int(r.number(t, "max_steps", set.trace.max_steps, path, 1, 1e8));
      set.trace.max_length = r.number(t, "max_length", set.trace.max_length, path, 0, 1e30);
      set.trace.min_speed = r.number(t, "min_speed", set.trace.min_speed, path, 0, 1e30);
      s.streamlines.push_back(set);
    }
  }

  if (const toml::node* n = root.get("looks")) {
    auto arr = n->as_array();
    if (!arr) r.fail(*n, "looks", "expected an array of tables ([[looks]])");
    for (std::size_t i = 0; i < arr->size(); ++i) {
      std::string path = "looks[" + std::to_string(i) + "].";
      const auto& t = r.table(*arr->get(i), path);
      std::string type = r.string(t, "type", "", path,
                                  {"tube", "density_volume", "scalar_volume", "vector_volume", "section", "arrows",
                                   "line_arrows", "box", "trace_volume", "bundle", "isosurface", "ribbon"});
      if (type.empty())
        r.fail(*arr->get(i), path + "type",
               "every look needs a type (tube, density_volume, scalar_volume, vector_volume, section, arrows, "
               "line_arrows, box, trace_volume, bundle, isosurface, ribbon)");
      if (type == "ribbon") {
        r.check_keys(t, path, {"type", "streamlines", "width", "twist", "color_by", "colormap", "color"});
        RibbonLookSpec v;
        v.streamlines = streamline_set_key(r, t, path, s.streamlines);
        v.width = r.number(t, "width", v.width, path, 1e-9, 1e9);
        v.twist = r.boolean(t, "twist", v.twist, path);
        v.color_by = r.string(t, "color_by", v.color_by, path, {"speed", "constant"});
        v.colormap = colormap_key(r, t, v.colormap, path);
        v.color = r.triple(t, "color", v.color, path);
        s.ribbons.push_back(v);
        continue;
      }
      if (type == "isosurface") {
        s.isosurfaces.push_back(parse_isosurface(r, t, path));
        continue;
      }
      if (type == "section") {
        s.sections.push_back(parse_section(r, t, path));
        continue;
      }
      if (type == "arrows") {
        s.arrows.push_back(parse_arrows(r, t, path));
        continue;
      }
      if (type == "line_arrows") {
        r.check_keys(t, path, {"type", "streamlines", "spacing", "length", "radius", "color_by", "colormap", "color"});
        LineArrowsLookSpec v;
        v.streamlines = streamline_set_key(r, t, path, s.streamlines);
        v.spacing = r.number(t, "spacing", v.spacing, path, 1e-9, 1e9);
        v.length = r.number(t, "length", v.length, path, 1e-9, 1e9);
        v.radius = r.number(t, "radius", v.radius, path, 0.01, 10);
        v.color_by = r.string(t, "color_by", v.color_by, path, {"speed", "constant"});
        v.colormap = colormap_key(r, t, v.colormap, path);
        v.color = r.triple(t, "color", v.color, path);
        s.line_arrows.push_back(v);
        continue;
      }
      if (type == "box") {
        r.check_keys(t, path, {"type", "radius", "color"});
        if (s.box) r.fail(*arr->get(i), path + "type", "only one box look per scene");
        BoxLookSpec b;
        b.radius = r.number(t, "radius", b.radius, path, 1e-9, 1e9);
        b.color = r.triple(t, "color", b.color, path);
        s.box = b;
        continue;
      }
      if (type == "scalar_volume") {
        s.scalar_volumes.push_back(parse_scalar_volume(r, t, path, s.streamlines));
        continue;
      }
      if (type == "bundle") {
        r.check_keys(t, path, {"type", "streamlines", "radius", "mask_spacing", "strip_radius", "stripes", "id_hash",
                               "rng_seed", "color_by", "colormap", "color"});
        BundleLookSpec v;
        v.streamlines = streamline_set_key(r, t, path, s.streamlines);
        v.line.radius = r.number(t, "radius", 0.02, path, 1e-9, 1e9);
        v.line.mask_spacing = r.number(t, "mask_spacing", v.line.radius / 3, path, v.line.radius / 64, 1e9);
        v.strip_radius = r.number(t, "strip_radius", 0.5 * v.line.mask_spacing, path, 1e-9, 1e9);
        v.line.stripes = int(r.number(t, "stripes", v.line.stripes, path, 1, 256));
        v.line.hash = parse_stripe_hash(r.string(t, "id_hash", "random", path, {"random", "index", "seed_position", "speed"}));
        v.line.rng_seed = std::uint64_t(r.number(t, "rng_seed", 1, path, 0, 9e15));
        v.color_by = r.string(t, "color_by", v.color_by, path, {"stripe", "speed", "constant"});
        v.colormap = colormap_key(r, t, v.colormap, path);
        v.color = r.triple(t, "color", v.color, path);
        s.bundles.push_back(v);
        continue;
      }
      if (type == "trace_volume") {
        s.trace_volumes.push_back(parse_trace_volume(r, t, path, s.streamlines));
        continue;
      }
      if (type == "vector_volume") {
        s.vector_volumes.push_back(parse_vector_volume(r, t, path));
        continue;
      }
      if (type == "tube") {
        r.check_keys(t, path, {"type", "streamlines", "radius", "color_by", "colormap", "color"});
        TubeLookSpec tube;
        tube.streamlines = streamline_set_key(r, t, path, s.streamlines);
        tube.radius = r.number(t, "radius", tube.radius, path, 1e-9, 1e9);
        tube.color_by = r.string(t, "color_by", tube.color_by, path, {"speed", "constant"});
        tube.colormap = colormap_key(r, t, tube.colormap, path);
        tube.color = r.triple(t, "color", tube.color, path);
        s.tubes.push_back(tube);
      } else {
        r.check_keys(t, path,
                     {"type", "voxel_size", "low", "emission_color", "emission", "absorption", "step_voxels", "half_float"});
        if (s.density) r.fail(*arr->get(i), path + "type", "only one density_volume look per scene");
        DensityLookSpec d;
        d.voxel_size = r.number(t, "voxel_size", d.voxel_size, path, 1e-9, 1e9);
        d.low = r.number(t, "low", d.low, path, 0, 0.999);
        d.emission_color = r.triple(t, "emission_color", d.emission_color, path);
        d.emission = r.number(t, "emission", d.emission, path, 0, 1e6);
        d.absorption = r.number(t, "absorption", d.absorption, path, 0, 1e6);
        d.step_voxels = r.number(t, "step_voxels", d.step_voxels, path, min_step_voxels, max_step_voxels);
        d.half_float = r.boolean(t, "half_float", d.half_float, path);
        s.density = d;
      }
    }
  }

  if (const toml::node* n = root.get("camera")) {
    const auto& t = r.table(*n, "camera");
    r.check_keys(t, "camera.", {"position", "look_at", "up", "fov", "focal_length", "sensor_width", "projection",
                                "ortho_width", "shift", "aperture_radius", "fstop", "focus_distance"});
    s.camera.position = r.camera_point(t, "position", s.camera.position, "camera.");
    s.camera.look_at = r.camera_point(t, "look_at", s.camera.look_at, "camera.");
    s.camera.up = r.direction(t, "up", s.camera.up, "camera.");
    s.camera.fov_deg = r.number(t, "fov", s.camera.fov_deg, "camera.", 1, 170);
    // Or as a photographer gives it (Blender's lens and sensor fit Horizontal):
    // fov = 2 atan(sensor_width / (2 focal_length)), both in millimetres.
    if (const toml::node* focal_node = t.get("focal_length")) {
      if (t.get("fov")) r.fail(*focal_node, "camera.focal_length", "give either fov or focal_length");
      const double focal = r.number(t, "focal_length", 50, "camera.", 1, 10000);
      const double sensor = r.number(t, "sensor_width", 36, "camera.", 1, 1000);
      s.camera.fov_deg = 2.0 * std::atan(0.5 * sensor / focal) * 180.0 / std::numbers::pi;
    } else if (t.get("sensor_width")) {
      r.fail(*t.get("sensor_width"), "camera.sensor_width", "only with focal_length");
    }
    s.camera.orthographic =
        r.string(t, "projection", "perspective", "camera.", {"perspective", "orthographic"}) == "orthographic";
    // Orthographic width: given, or what the perspective view shows at look_at.
    const double fit = 2.0 * distance(s.camera.position, s.camera.look_at) * std::tan(s.camera.fov_deg * std::numbers::pi / 360.0);
    s.camera.ortho_width = r.number(t, "ortho_width", fit, "camera.", 1e-12, max_camera_coordinate);
    if (s.camera.orthographic && !(s.camera.ortho_width <= max_camera_coordinate))
      r.fail(t, "camera", "the view fitted from position, look_at and fov is wider than 1e15; give ortho_width");
    if (const toml::node* shift_node = t.get("shift")) {
      const auto* a = shift_node->as_array();
      if (!a || a->size() != 2 || !(*a)[0].is_number() || !(*a)[1].is_number())
        r.fail(*shift_node, "camera.shift", "expected 2 numbers (fractions of the picture's larger side)");
      s.camera.shift_x = number_of((*a)[0]), s.camera.shift_y = number_of((*a)[1]);
      if (!(std::fabs(s.camera.shift_x) <= 10 && std::fabs(s.camera.shift_y) <= 10))
        r.fail(*shift_node, "camera.shift", "values must lie within [-10, 10]");
    }
    // Depth of field: a lens radius in world units, or Blender's f-stop of the
    // camera's focal length (millimetres as thousandths of a world unit, as Blender
    // reads them: radius = focal_length / 1000 / (2 fstop)).
    if (t.get("aperture_radius") && t.get("fstop"))
      r.fail(*t.get("fstop"), "camera.fstop", "give either aperture_radius or fstop");
    if (t.get("aperture_radius")) s.camera.aperture_radius = r.number(t, "aperture_radius", 0, "camera.", 0, max_camera_coordinate);
    if (t.get("fstop")) {
      const double sensor = t.get("sensor_width") ? r.number(t, "sensor_width", 36, "camera.", 1, 1000) : 36.0;
      const double focal_mm = 0.5 * sensor / std::tan(s.camera.fov_deg * std::numbers::pi / 360.0);
      s.camera.aperture_radius = focal_mm / 1000.0 / (2.0 * r.number(t, "fstop", 2.8, "camera.", 0.01, 1e6));
    }
    if (t.get("focus_distance")) s.camera.focus_distance = r.number(t, "focus_distance", 1, "camera.", 1e-12, max_camera_coordinate);
    // Without focus_distance the focus is look_at's distance, held to the same bound.
    if (s.camera.aperture_radius > 0 && !(s.camera.focus() <= max_camera_coordinate))
      r.fail(t, "camera", "look_at is more than 1e15 from the camera, too far to focus on; give focus_distance");
    if (s.camera.orthographic && s.camera.aperture_radius > 0)
      r.fail(*t.get(t.get("fstop") ? "fstop" : "aperture_radius"),
             t.get("fstop") ? "camera.fstop" : "camera.aperture_radius", "depth of field needs a perspective camera");
    if (distance(s.camera.position, s.camera.look_at) == 0 ||
        length(cross(s.camera.look_at - s.camera.position, s.camera.up)) == 0)
      r.fail(t, "camera", "position, look_at and up must span a view (distinct points, up not along the view)");
  }

  if (const toml::node* n = root.get("light")) {
    const auto& t = r.table(*n, "light");
    r.check_keys(t, "light.", {"direction", "color", "intensity", "angle", "preset"});
    LightDesc l;
    l.direction = r.direction(t, "direction", l.direction, "light.");
    l.color = r.triple(t, "color", l.color, "light.");
    l.intensity = r.number(t, "intensity", l.intensity, "light.", 0, 1e6);
    l.angle_deg = r.number(t, "angle", l.angle_deg, "light.", 0, 90);
    const std::string preset = r.string(t, "preset", "sun", "light.", {"sun", "three_point"});
    if (preset == "three_point") {
      if (t.get("direction")) r.fail(t, "light.direction", "the three_point preset places its lights from the camera");
      s.lights = three_point_lights(s.camera, l);
    } else {
      s.lights.push_back(l);
    }
  }


  // Illustration styles for every surface (scene/manifest.h, SurfaceStyle); the
  // tone's light is the scene's first sun, or one above the camera's left.
  if (const toml::node* n = root.get("style")) {
    const auto& t = r.table(*n, "style");
    r.check_keys(t, "style.", {"tone", "warm", "cool", "alpha", "beta", "silhouette", "silhouette_power",
                               "silhouette_color"});
    SurfaceStyle& st = s.render.style;
    st.tone = r.boolean(t, "tone", false, "style.");
    st.warm = r.triple(t, "warm", st.warm, "style.");
    st.cool = r.triple(t, "cool", st.cool, "style.");
    st.alpha = r.number(t, "alpha", st.alpha, "style.", 0, 1);
    st.beta = r.number(t, "beta", st.beta, "style.", 0, 1);
    st.silhouette = r.boolean(t, "silhouette", false, "style.");
    st.silhouette_power = r.number(t, "silhouette_power", st.silhouette_power, "style.", 0.01, 100);
    st.silhouette_color = r.triple(t, "silhouette_color", st.silhouette_color, "style.");
    if (!s.lights.empty()) {
      st.light = normalize(-s.lights.front().direction);
    } else {
      const Vec3 f = normalize(s.camera.look_at - s.camera.position);
      const Vec3 right = normalize(cross(f, s.camera.up)), up = cross(right, f);
      st.light = normalize(up * 1.0 - right * 0.6 - f * 0.5);
    }
  }

  if (const toml::node* n = root.get("render")) {
    const auto& t = r.table(*n, "render");
    r.check_keys(t, "render.", {"width", "height", "resolution", "background", "samples", "validation",
                                "simplify_pixels", "transparent", "print_inverted", "df3_bits"});
    // Presets for video and print; width and height, when given too, win.
    const std::string preset =
        r.string(t, "resolution", "", "render.", {"720p", "1080p", "1440p", "4k", "a4_300dpi", "a5_300dpi"});
    if (!preset.empty()) {
      const auto [w, h] = resolution_preset(preset);
      s.render.width = w, s.render.height = h;
    }
    s.render.width = int(r.number(t, "width", s.render.width, "render.", 1, 16384));
    s.render.height = int(r.number(t, "height", s.render.height, "render.", 1, 16384));
    s.render.background = r.triple(t, "background", s.render.background, "render.");
    s.render.samples = int(r.number(t, "samples", s.render.samples, "render.", 1, 65536));
    s.render.validation = r.boolean(t, "validation", s.render.validation, "render.");
    s.render.transparent = r.boolean(t, "transparent", s.render.transparent, "render.");
    s.render.print_inverted = r.boolean(t, "print_inverted", s.render.print_inverted, "render.");
    if (const toml::node* bits = t.get("df3_bits")) {
      s.render.df3_bits = int(r.number(t, "df3_bits", 16, "render.", 8, 32));
      if (s.render.df3_bits != 8 && s.render.df3_bits != 16 && s.render.df3_bits != 32)
        r.fail(*bits, "render.df3_bits", "must be 8, 16 or 32");
    }
    s.simplify_pixels = r.number(t, "simplify_pixels", s.simplify_pixels, "render.", 0, 100);
  }
  return s;
}

SceneSpec load_scene_file(const std::filesystem::path& file) {
  std::ifstream in(file);
  if (!in) throw InputError(file.string(), "", "cannot open scene file");
  std::stringstream text;
  text << in.rdbuf();
  SceneSpec spec = parse_scene(text.str(), file.string());
  // A field file named relative to the scene is found beside the scene, wherever
  // the program runs from.
  if (spec.field.rfind("builtin:", 0) != 0) {
    const std::size_t q = spec.field.find('?');
    const std::filesystem::path path = spec.field.substr(0, q);
    if (path.is_relative())
      spec.field = (file.parent_path() / path).lexically_normal().string() +
                   (q == std::string::npos ? "" : spec.field.substr(q));
  }
  for (auto& look : spec.trace_volumes)  // an appearance image named relative to the scene, likewise
    if (!is_builtin_appearance(look.appearance) && std::filesystem::path(look.appearance).is_relative())
      look.appearance = (file.parent_path() / look.appearance).lexically_normal().string();
  return spec;
}

const std::string& demo_scene_text() {
  static const std::string text = R"(# The demo: Crawfis's tornado, streamline tubes coloured by speed, and a
# speed-density volume, rendered by every backend.
name = "tornado"
field = "builtin:tornado?res=64&time=0"

[streamlines.core]
seeding = "random"
count = 40
rng_seed = 7
box_min = [0.25, 0.25, 0.05]
box_max = [0.75, 0.75, 0.5]
step = 0.004
max_steps = 400

[[looks]]
type = "tube"
streamlines = "core"
radius = 0.006
color_by = "speed"
colormap = "viridis"

[[looks]]
type = "density_volume"
voxel_size = 0.015625
low = 0.45
emission_color = [1.0, 0.42, 0.12]
emission = 3.0
absorption = 3.0

[camera]
position = [1.9, -1.5, 1.25]
look_at = [0.5, 0.5, 0.45]
fov = 38

[light]
direction = [-0.5, 0.8, -1.0]
intensity = 3.0

[render]
width = 320
height = 240
background = [0.015, 0.018, 0.025]
samples = 64
validation = false
)";
  return text;
}

}  // namespace flowscene

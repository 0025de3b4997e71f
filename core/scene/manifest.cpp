#include "scene/manifest.h"

#include "util/errors.h"

#include <nlohmann/json.hpp>

#include <algorithm>
#include <cmath>
#include <cstring>
#include <fstream>
#include <sstream>

namespace flowscene {

using nlohmann::ordered_json;

CurvesLayout curves_layout(std::size_t curves, std::size_t points) {
  CurvesLayout l;
  l.offsets = 0;
  l.positions = l.offsets + 4 * (curves + 1);
  l.radius = l.positions + 12 * points;
  l.color = l.radius + 4 * points;
  l.total = l.color + 12 * points;
  return l;
}

MeshLayout mesh_layout(const MeshDesc& d) {
  MeshLayout l;
  l.triangles = l.positions + 12 * d.vertices;
  l.color = l.triangles + 12 * d.triangles;
  l.total = l.color + 12 * (d.face_colors ? d.triangles : d.vertices);
  return l;
}

GlyphsLayout glyphs_layout(std::size_t instances) {
  GlyphsLayout l;
  l.vector = l.position + 12 * instances;
  l.color = l.vector + 12 * instances;
  l.total = l.color + 12 * instances;
  return l;
}

namespace {

ordered_json to_json(Point3 p) { return {p.x, p.y, p.z}; }
ordered_json to_json(Vec3 v) { return {v.x, v.y, v.z}; }
ordered_json to_json(const Rgb& c) { return {c[0], c[1], c[2]}; }
const char* to_string(Shading s) { return s == Shading::emission ? "emission" : "diffuse"; }
}  // namespace

const char* to_string(DepthCue c) {
  switch (c) {
    case DepthCue::lighting: return "lighting";
    case DepthCue::silhouette: return "silhouette";
    case DepthCue::tone: return "tone";
    case DepthCue::none: break;
  }
  return "none";
}

bool parse_depth_cue(const std::string& name, DepthCue& cue) {
  for (DepthCue c : {DepthCue::none, DepthCue::lighting, DepthCue::silhouette, DepthCue::tone})
    if (name == to_string(c)) {
      cue = c;
      return true;
    }
  return false;
}

namespace {

// Reads typed values out of JSON, naming the file and key path on any mismatch.
class JsonReader {
 public:
  explicit JsonReader(std::string file) : file_(std::move(file)) {}

  const ordered_json& at(const ordered_json& j, const std::string& key, const std::string& path) const {
    if (!j.is_object() || !j.contains(key)) fail(path + key, "missing");
    return j.at(key);
  }
  double number(const ordered_json& j, const std::string& key, const std::string& path) const {
    const auto& v = at(j, key, path);
    if (!v.is_number()) fail(path + key, "expected a number");
    return v.get<double>();
  }
  std::string string(const ordered_json& j, const std::string& key, const std::string& path) const {
    const auto& v = at(j, key, path);
    if (!v.is_string()) fail(path + key, "expected a string");
    return v.get<std::string>();
  }
  std::array<double, 3> triple(const ordered_json& j, const std::string& key, const std::string& path) const {
    const auto& v = at(j, key, path);
    if (!v.is_array() || v.size() != 3 || !v[0].is_number() || !v[1].is_number() || !v[2].is_number())
      fail(path + key, "expected an array of 3 numbers");
    return {v[0].get<double>(), v[1].get<double>(), v[2].get<double>()};
  }
  Point3 point(const ordered_json& j, const std::string& key, const std::string& path) const {
    auto t = triple(j, key, path);
    return {t[0], t[1], t[2]};
  }
  Vec3 vec(const ordered_json& j, const std::string& key, const std::string& path) const {
    auto t = triple(j, key, path);
    return {t[0], t[1], t[2]};
  }
  [[noreturn]] void fail(const std::string& key, const std::string& problem) const {
    throw InputError(file_, "key '" + key + "'", problem);
  }

 private:
  std::string file_;
};

}  // namespace

namespace {

ordered_json transfer_to_json(const TransferTable& t) {
  ordered_json j;
  j["t"] = t.t;
  j["absorption"] = t.absorption;
  j["emission"] = ordered_json::array();
  for (const Rgb& e : t.emission) j["emission"].push_back({e[0], e[1], e[2]});
  return j;
}

TransferTable transfer_from_json(const JsonReader& r, const ordered_json& j) {
  const std::string where = "volumes[].transfer.";
  TransferTable t;
  t.t.clear(), t.absorption.clear(), t.emission.clear();
  auto numbers = [&](const char* key) {
    std::vector<double> out;
    const auto& a = r.at(j, key, where);
    if (!a.is_array()) r.fail(where + key, "expected an array");
    for (const auto& x : a) {
      if (!x.is_number() || !std::isfinite(x.get<double>())) r.fail(where + key, "expected finite numbers");
      out.push_back(x.get<double>());
    }
    return out;
  };
  t.t = numbers("t");
  t.absorption = numbers("absorption");
  const auto& e = r.at(j, "emission", where);
  if (!e.is_array()) r.fail(where + "emission", "expected an array of [r, g, b]");
  for (const auto& c : e) {
    if (!c.is_array() || c.size() != 3 || !c[0].is_number() || !c[1].is_number() || !c[2].is_number())
      r.fail(where + "emission", "expected an array of [r, g, b]");
    t.emission.push_back({c[0].get<double>(), c[1].get<double>(), c[2].get<double>()});
  }
  const std::size_t n = t.t.size();
  if (n < 2 || n > TransferTable::max_entries) r.fail(where + "t", "needs 2 to 32 entries");
  if (t.absorption.size() != n || t.emission.size() != n) r.fail(where, "t, absorption and emission differ in length");
  if (t.t.front() != 0.0 || t.t.back() != 1.0) r.fail(where + "t", "must run from 0 to 1");
  for (std::size_t i = 1; i < n; ++i)
    if (!(t.t[i] > t.t[i - 1])) r.fail(where + "t", "must increase");
  return t;
}

// The segment of the table holding t and the fraction along it.
std::pair<std::size_t, double> locate_in(const std::vector<double>& ts, double t) {
  t = clamp_unit(t);
  std::size_t i = std::size_t(std::upper_bound(ts.begin(), ts.end(), t) - ts.begin());
  i = std::clamp<std::size_t>(i, 1, ts.size() - 1) - 1;
  const double span = ts[i + 1] - ts[i];
  return {i, span > 0 ? std::clamp((t - ts[i]) / span, 0.0, 1.0) : 0.0};
}

}  // namespace

double TransferTable::absorption_at(double x) const {
  auto [i, f] = locate_in(t, x);
  return absorption[i] + f * (absorption[i + 1] - absorption[i]);
}

Rgb TransferTable::emission_at(double x) const {
  auto [i, f] = locate_in(t, x);
  Rgb out;
  for (int k = 0; k < 3; ++k) out[k] = emission[i][k] + f * (emission[i + 1][k] - emission[i][k]);
  return out;
}

void TransferTable::evaluate(double x, double& a, Rgb& e) const {
  auto [i, f] = locate_in(t, x);
  a = absorption[i] + f * (absorption[i + 1] - absorption[i]);
  for (int k = 0; k < 3; ++k) e[k] = emission[i][k] + f * (emission[i + 1][k] - emission[i][k]);
}

std::string manifest_to_json(const Manifest& m) {
  ordered_json j;
  j["format"] = "flowscene-scene";
  j["manifest_version"] = manifest_version;
  j["scene_name"] = m.scene_name;
  j["coordinate_system"] = "right-handed, z up, world units";
  j["bounds"] = {{"min", to_json(m.bounds.min)}, {"max", to_json(m.bounds.max)}};
  j["camera"] = {{"type", m.camera.orthographic ? "orthographic" : "perspective"},
                 {"position", to_json(m.camera.position)},
                 {"look_at", to_json(m.camera.look_at)},
                 {"up", to_json(m.camera.up)},
                 {"fov_horizontal_deg", m.camera.fov_deg}};
  if (m.camera.orthographic) j["camera"]["ortho_width"] = m.camera.ortho_width;
  if (m.camera.shift_x != 0 || m.camera.shift_y != 0) j["camera"]["shift"] = {m.camera.shift_x, m.camera.shift_y};
  if (m.camera.aperture_radius > 0)
    j["camera"]["depth_of_field"] = {{"aperture_radius", m.camera.aperture_radius}, {"focus_distance", m.camera.focus()}};
  j["lights"] = ordered_json::array();
  for (const auto& l : m.lights)
    j["lights"].push_back({{"type", "sun"},
                           {"direction", to_json(l.direction)},
                           {"color", to_json(l.color)},
                           {"intensity", l.intensity},
                           {"angle_deg", l.angle_deg}});
  j["render"] = {{"width", m.render.width},
                 {"height", m.render.height},
                 {"background", to_json(m.render.background)},
                 {"samples", m.render.samples},
                 {"validation", m.render.validation}};
  if (m.render.transparent) j["render"]["transparent"] = true;
  if (m.render.print_inverted) j["render"]["print_inverted"] = true;
  if (m.render.df3_bits != 16) j["render"]["df3_bits"] = m.render.df3_bits;
  if (m.render.style.any()) {
    const SurfaceStyle& st = m.render.style;
    ordered_json style;
    if (st.tone)
      style["tone"] = {{"warm", to_json(st.warm)}, {"cool", to_json(st.cool)}, {"alpha", st.alpha},
                       {"beta", st.beta}, {"light", to_json(st.light)}};
    if (st.silhouette) style["silhouette"] = {{"power", st.silhouette_power}, {"color", to_json(st.silhouette_color)}};
    j["render"]["surface_style"] = style;
  }
  j["curves"] = ordered_json::array();
  for (const auto& c : m.curves) {
    CurvesLayout l = curves_layout(c.curves, c.points);
    j["curves"].push_back({{"name", c.name},
                           {"file", c.file},
                           {"curves", c.curves},
                           {"points", c.points},
                           {"shading", to_string(c.shading)},
                           {"layout",
                            {{"byte_order", "little"},
                             {"offsets", {{"byte_offset", l.offsets}, {"dtype", "uint32"}, {"count", c.curves + 1}}},
                             {"positions", {{"byte_offset", l.positions}, {"dtype", "float32"}, {"components", 3}}},
                             {"radius", {{"byte_offset", l.radius}, {"dtype", "float32"}, {"components", 1}}},
                             {"color", {{"byte_offset", l.color}, {"dtype", "float32"}, {"components", 3}}}}}});
  }
  j["volumes"] = ordered_json::array();
  for (const auto& v : m.volumes) {
    j["volumes"].push_back({{"name", v.name},
                            {"file", v.file},
                            {"grid", v.grid},
                            {"value_range", {v.value_min, v.value_max}},
                            {"transfer", transfer_to_json(v.transfer)},
                            {"emission_color", to_json(v.emission_color)},
                            {"emission", v.emission},
                            {"absorption", v.absorption},
                            {"step_voxels", v.step_voxels}});
    if (!v.color_grid.empty()) j["volumes"].back()["color_grid"] = v.color_grid;
    if (!v.normalization.empty()) j["volumes"].back()["normalization"] = v.normalization;
  }
  // Optional, as meshes and glyphs below.
  if (!m.trace_volumes.empty()) {
    j["trace_volumes"] = ordered_json::array();
    for (const auto& v : m.trace_volumes) {
      ordered_json grids{{"trace_id", v.trace_id}, {"trace_param", v.trace_param}, {"alpha", v.alpha}};
      if (!v.trace_id2.empty()) grids["trace_id2"] = v.trace_id2;
      if (!v.normal.empty()) grids["normal"] = v.normal;
      if (!v.speed.empty()) grids["speed"] = v.speed;
      ordered_json planes = ordered_json::array();
      for (const auto& c : v.clip_planes) planes.push_back({c[0], c[1], c[2], c[3]});
      j["trace_volumes"].push_back(
          {{"name", v.name},
           {"file", v.file},
           {"grids", grids},
           {"appearance", {{"file", v.appearance}, {"slices", v.slices}, {"param_shift", v.param_shift}}},
           {"emission", v.emission},
           {"absorption", v.absorption},
           {"step_voxels", v.step_voxels},
           {"depth_cue",
            {{"type", to_string(v.cue)},
             {"light", to_json(v.light)},
             {"k_diffuse", v.k_diffuse},
             {"specular", to_json(v.specular)},
             {"shininess", v.shininess},
             {"silhouette_power", v.silhouette_power},
             {"silhouette_color", to_json(v.silhouette_color)},
             {"warm", to_json(v.warm)},
             {"cool", to_json(v.cool)}}},
           {"speed_transfer", {{"speed_max", v.speed_max}, {"low", v.speed_low}, {"high", v.speed_high}}},
           {"clip_planes", planes}});
      if (!v.atlas.empty()) {
        ordered_json atlas{{"file", v.atlas},
                           {"dims", {v.atlas_dims[0], v.atlas_dims[1], v.atlas_dims[2]}},
                           {"tiles", {v.atlas_tiles[0], v.atlas_tiles[1]}},
                           {"origin", to_json(v.atlas_origin)},
                           {"voxel", v.atlas_voxel}};
        if (!v.atlas_normal.empty()) atlas["normal_file"] = v.atlas_normal;
        j["trace_volumes"].back()["tuple_atlas"] = atlas;
      }
    }
  }
  if (!m.isosurfaces.empty()) {
    j["isosurfaces"] = ordered_json::array();
    for (const auto& v : m.isosurfaces)
      j["isosurfaces"].push_back({{"name", v.name},
                                  {"file", v.file},
                                  {"grid", v.grid},
                                  {"level", v.level},
                                  {"color", to_json(v.color)},
                                  {"shading", to_string(v.shading)},
                                  {"specular", v.specular},
                                  {"shininess", v.shininess},
                                  {"step_voxels", v.step_voxels}});
  }
  auto mesh_json = [](const MeshDesc& d) {
    const MeshLayout l = mesh_layout(d);
    return ordered_json{{"name", d.name},
                        {"file", d.file},
                        {"vertices", d.vertices},
                        {"triangles", d.triangles},
                        {"color_domain", d.face_colors ? "face" : "point"},
                        {"shading", to_string(d.shading)},
                        {"layout",
                         {{"byte_order", "little"},
                          {"positions", l.positions},
                          {"triangles", l.triangles},
                          {"color", l.color},
                          {"total", l.total}}}};
  };
  // Optional arrays: written only when a look made them, so scenes without
  // sections or glyphs keep their manifests byte for byte.
  if (!m.meshes.empty()) {
    j["meshes"] = ordered_json::array();
    for (const auto& d : m.meshes) j["meshes"].push_back(mesh_json(d));
  }
  if (!m.glyphs.empty()) {
    j["glyphs"] = ordered_json::array();
    for (const auto& g : m.glyphs) {
      const GlyphsLayout l = glyphs_layout(g.instances);
      j["glyphs"].push_back({{"name", g.name},
                             {"file", g.file},
                             {"instances", g.instances},
                             {"shading", to_string(g.shading)},
                             {"layout",
                              {{"byte_order", "little"},
                               {"position", l.position},
                               {"vector", l.vector},
                               {"color", l.color},
                               {"total", l.total}}},
                             {"shape", mesh_json(g.shape)}});
    }
  }
  if (!m.overlays.empty()) {
    j["overlays"] = ordered_json::array();
    for (const auto& o : m.overlays)
      j["overlays"].push_back({{"name", o.name}, {"file", o.file}, {"rect", o.rect}});
  }
  return j.dump(2) + "\n";
}

namespace {
Manifest read_manifest_json(const std::filesystem::path& file) {
  std::ifstream in(file);
  if (!in) throw InputError(file.string(), "", "cannot open manifest");
  ordered_json j;
  try {
    j = ordered_json::parse(in);
  } catch (const nlohmann::json::parse_error& e) {
    throw InputError(file.string(), "byte " + std::to_string(e.byte), "not valid JSON");
  }
  JsonReader r(file.string());
  if (r.string(j, "format", "") != "flowscene-scene") r.fail("format", "not a flowscene scene");
  const double version = r.number(j, "manifest_version", "");
  if (version != manifest_version) {
    std::ostringstream text;
    text << "version " << version << " is not supported (this build reads " << manifest_version << ")";
    r.fail("manifest_version", text.str());
  }

  Manifest m;
  m.scene_name = r.string(j, "scene_name", "");
  const auto& b = r.at(j, "bounds", "");
  m.bounds = {r.point(b, "min", "bounds."), r.point(b, "max", "bounds.")};
  const auto& c = r.at(j, "camera", "");
  m.camera.position = r.point(c, "position", "camera.");
  m.camera.look_at = r.point(c, "look_at", "camera.");
  m.camera.up = r.vec(c, "up", "camera.");
  m.camera.fov_deg = r.number(c, "fov_horizontal_deg", "camera.");
  if (!(m.camera.fov_deg > 0 && m.camera.fov_deg < 180)) r.fail("camera.fov_horizontal_deg", "must be in (0, 180)");
  if (c.contains("type")) {
    const std::string type = r.string(c, "type", "camera.");
    if (type != "perspective" && type != "orthographic") r.fail("camera.type", "must be perspective or orthographic");
    m.camera.orthographic = type == "orthographic";
  }
  if (c.contains("shift")) {
    const auto& sh = c.at("shift");
    if (!sh.is_array() || sh.size() != 2 || !sh[0].is_number() || !sh[1].is_number())
      r.fail("camera.shift", "expected 2 numbers");
    m.camera.shift_x = sh[0].get<double>(), m.camera.shift_y = sh[1].get<double>();
  }
  if (c.contains("depth_of_field")) {
    const auto& dof = c.at("depth_of_field");
    m.camera.aperture_radius = r.number(dof, "aperture_radius", "camera.depth_of_field.");
    m.camera.focus_distance = r.number(dof, "focus_distance", "camera.depth_of_field.");
    if (!(m.camera.aperture_radius >= 0) || !(m.camera.focus_distance > 0))
      r.fail("camera.depth_of_field", "needs aperture_radius >= 0 and focus_distance > 0");
    if (m.camera.orthographic && m.camera.aperture_radius > 0)
      r.fail("camera.depth_of_field", "depth of field needs a perspective camera");
  }
  if (m.camera.orthographic) {
    m.camera.ortho_width = r.number(c, "ortho_width", "camera.");
    if (!(m.camera.ortho_width > 0)) r.fail("camera.ortho_width", "must be positive");
  }
  for (double v : {m.camera.position.x, m.camera.position.y, m.camera.position.z, m.camera.look_at.x,
                   m.camera.look_at.y, m.camera.look_at.z, m.camera.ortho_width, m.camera.aperture_radius,
                   m.camera.focus_distance})
    if (!(std::fabs(v) <= max_camera_coordinate))
      r.fail("camera", "positions and lens sizes must lie within +-1e15");

  for (const auto& l : r.at(j, "lights", "")) {
    m.lights.push_back({r.vec(l, "direction", "lights[]."), r.triple(l, "color", "lights[]."),
                        r.number(l, "intensity", "lights[].")});
    if (!(length(m.lights.back().direction) > 0)) r.fail("lights[].direction", "must not be zero");
    if (l.contains("angle_deg")) m.lights.back().angle_deg = r.number(l, "angle_deg", "lights[].");
  }

  const auto& rd = r.at(j, "render", "");
  m.render.width = int(r.number(rd, "width", "render."));
  m.render.height = int(r.number(rd, "height", "render."));
  if (m.render.width < 1 || m.render.height < 1 || m.render.width > 16384 || m.render.height > 16384)
    r.fail("render.width/height", "image size must be within 1..16384");
  m.render.background = r.triple(rd, "background", "render.");
  m.render.samples = int(r.number(rd, "samples", "render."));
  if (m.render.samples < 1 || m.render.samples > 65536) r.fail("render.samples", "must be within 1..65536");
  m.render.validation = r.at(rd, "validation", "render.").get<bool>();
  if (rd.contains("print_inverted")) {
    if (!rd.at("print_inverted").is_boolean()) r.fail("render.print_inverted", "expected true or false");
    m.render.print_inverted = rd.at("print_inverted").get<bool>();
  }
  if (rd.contains("df3_bits")) {
    const double bits = r.number(rd, "df3_bits", "render.");
    if (bits != 8 && bits != 16 && bits != 32) r.fail("render.df3_bits", "must be 8, 16 or 32");
    m.render.df3_bits = int(bits);
  }
  if (rd.contains("surface_style")) {
    const auto& st = rd.at("surface_style");
    SurfaceStyle& style = m.render.style;
    const std::string w = "render.surface_style.";
    if (!st.is_object()) r.fail("render.surface_style", "expected an object");
    if (st.contains("tone")) {
      const auto& t = st.at("tone");
      style.tone = true;
      style.warm = r.triple(t, "warm", w + "tone.");
      style.cool = r.triple(t, "cool", w + "tone.");
      style.alpha = r.number(t, "alpha", w + "tone.");
      style.beta = r.number(t, "beta", w + "tone.");
      style.light = r.vec(t, "light", w + "tone.");
      if (!(length(style.light) > 0)) r.fail(w + "tone.light", "must not be zero");
      style.light = normalize(style.light);
      if (!(style.alpha >= 0 && style.alpha <= 1 && style.beta >= 0 && style.beta <= 1))
        r.fail(w + "tone.alpha", "alpha and beta must lie in [0, 1]");
    }
    if (st.contains("silhouette")) {
      const auto& t = st.at("silhouette");
      style.silhouette = true;
      style.silhouette_power = r.number(t, "power", w + "silhouette.");
      style.silhouette_color = r.triple(t, "color", w + "silhouette.");
      if (!(style.silhouette_power > 0)) r.fail(w + "silhouette.power", "must be positive");
    }
  }
  if (rd.contains("transparent")) {
    if (!rd.at("transparent").is_boolean()) r.fail("render.transparent", "expected true or false");
    m.render.transparent = rd.at("transparent").get<bool>();
  }

  auto count = [&](const ordered_json& o, const char* key, const std::string& where) {
    const double x = r.number(o, key, where);
    if (!(x >= 0 && x <= 4e9) || x != std::floor(x)) r.fail(where + key, "expected a count");
    return std::size_t(x);
  };
  for (const auto& cj : r.at(j, "curves", "")) {
    CurvesDesc d;
    d.name = r.string(cj, "name", "curves[].");
    d.file = r.string(cj, "file", "curves[].");
    d.curves = count(cj, "curves", "curves[].");
    d.points = count(cj, "points", "curves[].");
    std::string shading = r.string(cj, "shading", "curves[].");
    if (shading != "emission" && shading != "diffuse") r.fail("curves[].shading", "unknown shading '" + shading + "'");
    d.shading = shading == "emission" ? Shading::emission : Shading::diffuse;
    m.curves.push_back(d);
  }
  for (const auto& vj : r.at(j, "volumes", "")) {
    VolumeDesc v;
    v.name = r.string(vj, "name", "volumes[].");
    v.file = r.string(vj, "file", "volumes[].");
    v.grid = r.string(vj, "grid", "volumes[].");
    if (vj.contains("value_range")) {
      const auto& range = vj.at("value_range");
      if (!range.is_array() || range.size() != 2 || !range[0].is_number() || !range[1].is_number())
        r.fail("volumes[].value_range", "expected [min, max]");
      v.value_min = range[0].get<double>(), v.value_max = range[1].get<double>();
      if (!(v.value_max > v.value_min)) r.fail("volumes[].value_range", "max must exceed min");
    }
    if (vj.contains("transfer")) v.transfer = transfer_from_json(r, vj.at("transfer"));
    if (vj.contains("color_grid")) v.color_grid = r.string(vj, "color_grid", "volumes[].");
    if (vj.contains("normalization")) v.normalization = r.string(vj, "normalization", "volumes[].");
    v.emission_color = r.triple(vj, "emission_color", "volumes[].");
    v.emission = r.number(vj, "emission", "volumes[].");
    v.absorption = r.number(vj, "absorption", "volumes[].");
    v.step_voxels = r.number(vj, "step_voxels", "volumes[].");
    if (!valid_step_voxels(v.step_voxels)) r.fail("volumes[].step_voxels", "must lie within 0.01 .. 100");
    m.volumes.push_back(v);
  }
  auto shading = [&](const ordered_json& o, const std::string& where) {
    const std::string s = r.string(o, "shading", where);
    if (s != "emission" && s != "diffuse") r.fail(where + "shading", "unknown shading '" + s + "'");
    return s == "emission" ? Shading::emission : Shading::diffuse;
  };
  auto mesh = [&](const ordered_json& o, const std::string& where) {
    MeshDesc d;
    d.name = r.string(o, "name", where);
    d.file = r.string(o, "file", where);
    d.vertices = count(o, "vertices", where);
    d.triangles = count(o, "triangles", where);
    const std::string domain = r.string(o, "color_domain", where);
    if (domain != "face" && domain != "point") r.fail(where + "color_domain", "expected \"face\" or \"point\"");
    d.face_colors = domain == "face";
    d.shading = shading(o, where);
    return d;
  };
  if (j.contains("meshes"))
    for (const auto& o : j.at("meshes")) m.meshes.push_back(mesh(o, "meshes[]."));
  if (j.contains("glyphs"))
    for (const auto& o : j.at("glyphs")) {
      GlyphsDesc g;
      g.name = r.string(o, "name", "glyphs[].");
      g.file = r.string(o, "file", "glyphs[].");
      g.instances = count(o, "instances", "glyphs[].");
      g.shading = shading(o, "glyphs[].");
      g.shape = mesh(r.at(o, "shape", "glyphs[]."), "glyphs[].shape.");
      m.glyphs.push_back(g);
    }
  if (j.contains("trace_volumes"))
    for (const auto& o : j.at("trace_volumes")) {
      const std::string where = "trace_volumes[].";
      TraceVolumeDesc v;
      v.name = r.string(o, "name", where);
      v.file = r.string(o, "file", where);
      const auto& grids = r.at(o, "grids", where);
      v.trace_id = r.string(grids, "trace_id", where + "grids.");
      v.trace_param = r.string(grids, "trace_param", where + "grids.");
      v.alpha = r.string(grids, "alpha", where + "grids.");
      if (grids.contains("trace_id2")) v.trace_id2 = r.string(grids, "trace_id2", where + "grids.");
      if (grids.contains("normal")) v.normal = r.string(grids, "normal", where + "grids.");
      if (grids.contains("speed")) v.speed = r.string(grids, "speed", where + "grids.");
      const auto& app = r.at(o, "appearance", where);
      v.appearance = r.string(app, "file", where + "appearance.");
      v.slices = int(count(app, "slices", where + "appearance."));
      if (v.slices < 1) r.fail(where + "appearance.slices", "must be at least 1");
      v.param_shift = r.number(app, "param_shift", where + "appearance.");
      v.emission = r.number(o, "emission", where);
      v.absorption = r.number(o, "absorption", where);
      v.step_voxels = r.number(o, "step_voxels", where);
      if (!valid_step_voxels(v.step_voxels)) r.fail(where + "step_voxels", "must lie within 0.01 .. 100");
      const auto& cue = r.at(o, "depth_cue", where);
      const std::string type = r.string(cue, "type", where + "depth_cue.");
      if (!parse_depth_cue(type, v.cue))
        r.fail(where + "depth_cue.type", "unknown cue '" + type + "' (none, lighting, silhouette, tone)");
      v.light = r.vec(cue, "light", where + "depth_cue.");
      if (!(length(v.light) > 0)) r.fail(where + "depth_cue.light", "must not be zero");
      v.light = normalize(v.light);
      v.k_diffuse = r.number(cue, "k_diffuse", where + "depth_cue.");
      v.specular = r.triple(cue, "specular", where + "depth_cue.");
      v.shininess = r.number(cue, "shininess", where + "depth_cue.");
      v.silhouette_power = r.number(cue, "silhouette_power", where + "depth_cue.");
      v.silhouette_color = r.triple(cue, "silhouette_color", where + "depth_cue.");
      v.warm = r.triple(cue, "warm", where + "depth_cue.");
      v.cool = r.triple(cue, "cool", where + "depth_cue.");
      const auto& st = r.at(o, "speed_transfer", where);
      v.speed_max = r.number(st, "speed_max", where + "speed_transfer.");
      v.speed_low = r.number(st, "low", where + "speed_transfer.");
      v.speed_high = r.number(st, "high", where + "speed_transfer.");
      if (!(v.speed_max > 0)) r.fail(where + "speed_transfer.speed_max", "must be positive");
      for (const auto& plane : r.at(o, "clip_planes", where)) {
        if (!plane.is_array() || plane.size() != 4) r.fail(where + "clip_planes", "expected [a, b, c, d] per plane");
        std::array<double, 4> coefficients{};
        for (std::size_t k = 0; k < 4; ++k) {
          if (!plane[k].is_number()) r.fail(where + "clip_planes", "expected [a, b, c, d] per plane");
          coefficients[k] = plane[k].get<double>();
        }
        v.clip_planes.push_back(coefficients);
      }
      if (o.contains("tuple_atlas")) {
        const auto& atlas = o.at("tuple_atlas");
        const std::string aw = where + "tuple_atlas.";
        v.atlas = r.string(atlas, "file", aw);
        if (atlas.contains("normal_file")) v.atlas_normal = r.string(atlas, "normal_file", aw);
        const auto& dims = r.at(atlas, "dims", aw);
        const auto& tiles = r.at(atlas, "tiles", aw);
        if (!dims.is_array() || dims.size() != 3 || !tiles.is_array() || tiles.size() != 2)
          r.fail(aw + "dims", "expected dims [nx, ny, nz] and tiles [columns, rows]");
        for (std::size_t k = 0; k < 3; ++k) v.atlas_dims[k] = dims[k].is_number_integer() ? dims[k].get<int>() : -1;
        for (std::size_t k = 0; k < 2; ++k) v.atlas_tiles[k] = tiles[k].is_number_integer() ? tiles[k].get<int>() : -1;
        if (*std::min_element(v.atlas_dims.begin(), v.atlas_dims.end()) < 1 || v.atlas_tiles[0] < 1 || v.atlas_tiles[1] < 1 ||
            v.atlas_tiles[0] * v.atlas_tiles[1] < v.atlas_dims[2])
          r.fail(aw + "tiles", "needs positive dims and columns * rows >= nz");
        v.atlas_origin = r.point(atlas, "origin", aw);
        v.atlas_voxel = r.number(atlas, "voxel", aw);
        if (!(v.atlas_voxel > 0)) r.fail(aw + "voxel", "must be positive");
      }
      m.trace_volumes.push_back(v);
    }
  if (j.contains("isosurfaces"))
    for (const auto& o : j.at("isosurfaces")) {
      const std::string where = "isosurfaces[].";
      IsosurfaceDesc v;
      v.name = r.string(o, "name", where);
      v.file = r.string(o, "file", where);
      v.grid = r.string(o, "grid", where);
      v.level = r.number(o, "level", where);
      v.color = r.triple(o, "color", where);
      v.shading = shading(o, where);
      v.specular = r.number(o, "specular", where);
      v.shininess = r.number(o, "shininess", where);
      if (!(v.specular >= 0)) r.fail(where + "specular", "must be at least 0");
      if (!(v.shininess >= 1)) r.fail(where + "shininess", "must be at least 1");
      v.step_voxels = r.number(o, "step_voxels", where);
      if (!valid_step_voxels(v.step_voxels)) r.fail(where + "step_voxels", "must lie within 0.01 .. 100");
      m.isosurfaces.push_back(v);
    }
  if (j.contains("overlays"))
    for (const auto& o : j.at("overlays")) {
      OverlayDesc d;
      d.name = r.string(o, "name", "overlays[].");
      d.file = r.string(o, "file", "overlays[].");
      const auto& rect = r.at(o, "rect", "overlays[].");
      if (!rect.is_array() || rect.size() != 4) r.fail("overlays[].rect", "expected [x0, y0, x1, y1]");
      for (int k = 0; k < 4; ++k) {
        if (!rect[std::size_t(k)].is_number()) r.fail("overlays[].rect", "expected [x0, y0, x1, y1]");
        d.rect[std::size_t(k)] = rect[std::size_t(k)].get<double>();
      }
      if (!(d.rect[0] >= 0 && d.rect[0] < d.rect[2] && d.rect[2] <= 1 && d.rect[1] >= 0 && d.rect[1] < d.rect[3] &&
            d.rect[3] <= 1))
        r.fail("overlays[].rect", "needs 0 <= x0 < x1 <= 1 and 0 <= y0 < y1 <= 1");
      m.overlays.push_back(d);
    }
  return m;
}
}  // namespace

Manifest read_manifest(const std::filesystem::path& file) {
  // A value of the wrong JSON type, or a number beyond double, is the file's fault.
  try {
    return read_manifest_json(file);
  } catch (const nlohmann::json::exception& e) {
    throw InputError(file.string(), "", std::string("unexpected JSON value (") + e.what() + ")");
  }
}

namespace {
// Reads a whole binary file whose size the manifest fixes.
std::string read_sized_file(const std::filesystem::path& file, std::size_t expected, const char* what) {
  std::error_code ec;
  auto size = std::filesystem::file_size(file, ec);
  if (ec) throw InputError(file.string(), "", std::string("cannot read ") + what + " file");
  if (size != expected)
    throw InputError(file.string(), "byte " + std::to_string(size),
                     "size does not match the manifest (" + std::to_string(expected) + " bytes expected)");
  std::ifstream in(file, std::ios::binary);
  std::string bytes(expected, '\0');
  in.read(bytes.data(), std::streamsize(expected));
  if (!in) throw InputError(file.string(), "", "short read");
  return bytes;
}
template <typename T>
std::vector<T> slice(const std::string& bytes, std::size_t offset, std::size_t count) {
  std::vector<T> out(count);
  if (count) std::memcpy(out.data(), bytes.data() + offset, count * sizeof(T));
  return out;
}
}  // namespace

MeshData read_mesh_file(const std::filesystem::path& file, const MeshDesc& d) {
  const MeshLayout l = mesh_layout(d);
  const std::string bytes = read_sized_file(file, l.total, "mesh");
  MeshData m;
  m.positions = slice<float>(bytes, l.positions, 3 * d.vertices);
  m.triangles = slice<std::uint32_t>(bytes, l.triangles, 3 * d.triangles);
  m.color = slice<float>(bytes, l.color, 3 * (d.face_colors ? d.triangles : d.vertices));
  for (std::size_t i = 0; i < m.triangles.size(); ++i)
    if (m.triangles[i] >= d.vertices)
      throw InputError(file.string(), "byte " + std::to_string(l.triangles + 4 * i),
                       "triangle index " + std::to_string(m.triangles[i]) + " is not below the vertex count");
  return m;
}

GlyphsData read_glyphs_file(const std::filesystem::path& file, std::size_t instances) {
  const GlyphsLayout l = glyphs_layout(instances);
  const std::string bytes = read_sized_file(file, l.total, "glyphs");
  return {slice<float>(bytes, l.position, 3 * instances), slice<float>(bytes, l.vector, 3 * instances),
          slice<float>(bytes, l.color, 3 * instances)};
}

CurvesData read_curves_file(const std::filesystem::path& file, std::size_t curves, std::size_t points) {
  const CurvesLayout l = curves_layout(curves, points);
  const std::string bytes = read_sized_file(file, l.total, "curves");
  CurvesData d;
  d.offsets = slice<std::uint32_t>(bytes, l.offsets, curves + 1);
  d.positions = slice<float>(bytes, l.positions, 3 * points);
  d.radius = slice<float>(bytes, l.radius, points);
  d.color = slice<float>(bytes, l.color, 3 * points);
  if (d.offsets.front() != 0 || d.offsets.back() != points)
    throw InputError(file.string(), "byte 0", "curve offsets do not span the points");
  for (std::size_t c = 0; c < curves; ++c)
    if (d.offsets[c + 1] < d.offsets[c])
      throw InputError(file.string(), "byte " + std::to_string(4 * (c + 1)), "curve offsets decrease");
  return d;
}

}  // namespace flowscene

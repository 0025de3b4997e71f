// The exported scene's manifest (manifest.json): the one description that the
// reference ray caster, the Blender add-on and the POV-Ray scene all read.
//
// The schema is documented in docs/manifest.md; bump manifest_version on any
// incompatible change. Paths inside the manifest are relative to its folder.
// Colours are linear RGB (not sRGB-encoded); lengths are world units; the world is
// right-handed with z up.
#pragma once

#include "util/vec3.h"

#include <array>
#include <cmath>
#include <filesystem>
#include <string>
#include <vector>

namespace flowscene {

inline constexpr int manifest_version = 1;
// The largest camera coordinate or lens size a manifest may give: rays start at
// these in single precision, which Embree refuses beyond about 1.8e18 (an
// assertion that ends the process). Scene files are held to the same bound.
inline constexpr double max_camera_coordinate = 1e15;

using Rgb = std::array<double, 3>;

struct CameraDesc {
  Point3 position{2, -2, 1.5};
  Point3 look_at{0.5, 0.5, 0.5};
  Vec3 up{0, 0, 1};
  double fov_deg = 40;  // full horizontal field of view, degrees (perspective)
  // Orthographic: parallel rays along the view; the picture spans ortho_width world
  // units across (and ortho_width * height / width up), centred on the view axis.
  bool orthographic = false;
  double ortho_width = 1;
  // Lens shift (Blender's shift_x, shift_y): the picture moves across the image
  // plane by these fractions of its larger side, the view axis staying put.
  double shift_x = 0, shift_y = 0;
  // Depth of field (perspective only): a thin lens, a disc of this radius (world
  // units) around `position` in the image plane, focused on the plane at
  // focus_distance along the view (scene files default it to look_at's depth). A point at depth z then
  // blurs into a disc of diameter 2 aperture_radius |z - focus| / z on the focus
  // plane, in every renderer (Blender's aperture radius is focal_length / (2
  // f-stop); POV-Ray's `aperture` is twice the lens's diameter, measured).
  double aperture_radius = 0;
  double focus_distance = 0;
  double focus() const { return focus_distance > 0 ? focus_distance : distance(position, look_at); }
};

struct LightDesc {
  Vec3 direction{-1, -1, -1};  // direction the light travels (sun), world
  Rgb color{1, 1, 1};
  double intensity = 3.0;  // irradiance at normal incidence, linear units
  // Angular diameter of the light's disc, degrees: the softness of the shadows
  // Blender and POV-Ray cast (the reference casts none).
  double angle_deg = 2.0;
  // Discs up to 2.5 degrees (the default's 2) cast hard shadows in the reference and
  // POV-Ray: their penumbra is under a pixel at figure sizes, and POV-Ray's area
  // light would cost up to 16 shadow rays through every medium.
  bool soft_shadows() const { return angle_deg > 2.5; }
};

// How a surface or volume is shaded. `emission` is the validation material: every
// renderer shows the stored colour exactly, so their pictures can be compared.
enum class Shading { emission, diffuse };

// A set of curves drawn as round tubes. The binary file holds, little-endian and in
// this order: offsets (uint32, curves+1), positions (float32 x3, points), radius
// (float32, points), color (float32 x3, linear RGB, points).
struct CurvesDesc {
  std::string name;
  std::string file;  // relative to the manifest
  std::size_t curves = 0;
  std::size_t points = 0;
  Shading shading = Shading::emission;
};

// Byte offsets of each array inside a curves file.
struct CurvesLayout {
  std::size_t offsets = 0, positions = 0, radius = 0, color = 0, total = 0;
};
CurvesLayout curves_layout(std::size_t curves, std::size_t points);

// The ray-march step, in voxels, wherever one is given (scene files, manifests,
// `flowscene reference --step`): finer than 0.01 a 256^3 volume would take tens of
// thousands of samples a ray, coarser than 100 skips whole volumes.
inline constexpr double min_step_voxels = 0.01, max_step_voxels = 100;
inline bool valid_step_voxels(double s) { return s >= min_step_voxels && s <= max_step_voxels; }

// t clamped to [0, 1], as std::clamp(t, 0.0, 1.0) for every number, and NaN to 0:
// a NaN voxel (a hole in another tool's grid) then shows what t = 0 shows instead
// of indexing a table with an undefined integer.
inline double clamp_unit(double t) { return t >= 0 ? (t <= 1 ? t : 1.0) : 0.0; }

// An emission-absorption volume over a named OpenVDB float grid d(x):
// absorption coefficient sigma_a = absorption * d (1/world unit), emitted radiance
// per unit length = emission * d * emission_color.
// How a volume's grid value s becomes emission and absorption, the same in every
// renderer: t = clamp((s - value_min) / (value_max - value_min), 0, 1), then
// piecewise-linear tables over t give A(t) (opacity) and E(t) (opacity times
// colour). At most 32 entries, Blender's colour-ramp limit, so each renderer can
// hold the table exactly (a Blender ColorRamp, a POV-Ray color_map).
struct TransferTable {
  std::vector<double> t{0.0, 1.0};           // increasing, from 0 to 1
  std::vector<double> absorption{0.0, 1.0};  // A(t), in [0, 1]
  std::vector<Rgb> emission{Rgb{0, 0, 0}, Rgb{1, 1, 1}};  // E(t), linear RGB

  static constexpr std::size_t max_entries = 32;
  // A and E at t (clamped to [0, 1]).
  double absorption_at(double t) const;
  Rgb emission_at(double t) const;
  void evaluate(double t, double& a, Rgb& e) const;  // both with one search
};

struct VolumeDesc {
  std::string name;
  std::string file;  // .vdb, relative to the manifest
  std::string grid = "density";
  double value_min = 0, value_max = 1;  // the grid values that map to t = 0 and t = 1
  std::string normalization;            // optional: what the grid values mean (line densities)
  TransferTable transfer;
  // When set, a Vec3 grid in the same file holding each voxel's colour (linear
  // RGB): the emission is then emission * A(t) * colour * tint, and E(t) unused.
  std::string color_grid;
  Rgb emission_color{1, 1, 1};  // a tint on E(t)
  double emission = 1.0;        // emitted radiance per world unit: emission * E(t) * tint
  double absorption = 1.0;      // absorption coefficient per world unit: absorption * A(t)
  double step_voxels = 0.5;     // ray-march step for the renderers that take one
  // t of a grid value.
  double normalized(double s) const {
    return clamp_unit((s - value_min) / (value_max - value_min));
  }
};

// A trace volume with deferred appearance (seed 003, sec. 3.3.5-3.6): grids of
// trace tuples (volume/trace_volume.h) looked up through an appearance texture
// (shape/appearance_texture.h) at render time, so a new look changes only this
// description and the texture, never the .vdb. Every renderer evaluates, at each
// sample x (tuple fetched from the nearest voxel, alpha trilinear):
//   (C, A)  = texture(u = trace_id, v = trace_param + param_shift, w = trace_id2)
//   a       = alpha * A * T(speed / speed_max) * [x on the kept side of every clip plane]
//   T(s)    = 1 for speed_low <= s <= speed_high, else 0        (fig 3.25 b)
//   colour  = none:       C
//             lighting:   C kd max(N.L, 0) + Cspec max(N.H, 0)^ks    (eq 3.5)
//             silhouette: C |N.E|^p + Cs (1 - |N.E|^p)               (eq 3.6)
//             tone:       Cw C max(N.L, 0) + Cc (1 - max(N.L, 0))    (eq 3.7)
// with N the normalized normal grid, L towards the light, E towards the eye,
// H = normalize(L + E); then emission-absorption with absorption coefficient
// absorption * a and emitted radiance emission * a * colour per world unit.
enum class DepthCue { none, lighting, silhouette, tone };
const char* to_string(DepthCue c);
bool parse_depth_cue(const std::string& name, DepthCue& cue);  // none, lighting, silhouette, tone

struct TraceVolumeDesc {
  std::string name;
  std::string file;  // .vdb with the grids, relative to the manifest
  // Grid names; the optional ones are empty when the look does not read them.
  std::string trace_id = "trace_id", trace_param = "trace_param", alpha = "alpha";
  std::string trace_id2, normal, speed;
  std::string appearance;  // RGBA PNG (sRGB, straight alpha), relative to the manifest
  int slices = 1;          // appearance slices side by side (a 3D texture's atlas)
  double param_shift = 0;  // delta of eq 3.4 (animation), in units of v
  double emission = 8, absorption = 8;  // per world unit at a = 1
  double step_voxels = 0.5;
  DepthCue cue = DepthCue::none;
  Vec3 light{0, 0, 1};      // unit, towards the light
  double k_diffuse = 1.0;   // kd
  Rgb specular{0.4, 0.4, 0.4};
  double shininess = 24;    // ks
  double silhouette_power = 2;   // p: the larger, the thicker the outline
  Rgb silhouette_color{0, 0, 0};
  Rgb warm{1.0, 0.8, 0.45}, cool{0.08, 0.12, 0.4};
  double speed_max = 1, speed_low = 0, speed_high = 1;  // the speed transfer (needs the speed grid)
  std::vector<std::array<double, 4>> clip_planes;      // keep a x + b y + c z + d >= 0
  // The same tuples laid out as 2D tiles for renderers that cannot fetch a volume
  // grid's nearest voxel (Blender's Cycles blends neighbours): 32-bit float EXRs,
  // slice k of the voxel box at tile (k % tiles[0], k / tiles[0]), tile rows from
  // the image's top, texel (i, j) of a tile = voxel (i, j, k); voxel (0, 0, 0) of the
  // box is centred at atlas_origin. RGBA = trace_id, trace_param, trace_id2 (0.5
  // when absent), speed / speed_max (0 when absent); the normal atlas RGB = normal.
  std::string atlas, atlas_normal;
  std::array<int, 3> atlas_dims{0, 0, 0};
  std::array<int, 2> atlas_tiles{0, 0};
  Point3 atlas_origin{0, 0, 0};
  double atlas_voxel = 0;
};

// An isosurface of a scalar grid: where the trilinear interpolant of the grid
// (inactive voxels read its background, which lies below the level) equals
// `level`. The reference finds it exactly, cell by cell (seed 000's first zero;
// render/isosurface_render.h), so step_voxels, kept for manifests that give it,
// is read by no renderer; Blender meshes it (Volume to Mesh), POV-Ray draws an
// isosurface object over the grid's df3. Shaded as the other surfaces (emission
// in validation mode) with normals from the grid's gradient, plus, when lit, a
// Blinn-Phong highlight: specular * intensity * max(N.H, 0)^shininess per sun.
struct IsosurfaceDesc {
  std::string name;
  std::string file;  // .vdb, relative to the manifest
  std::string grid;
  double level = 0;
  Rgb color{0.8, 0.8, 0.8};  // linear RGB
  Shading shading = Shading::emission;
  double specular = 0.25, shininess = 40;
  double step_voxels = 0.5;
};

// A triangle mesh (sections, boxes). The binary file holds, little-endian and in
// this order: positions (float32 x3, vertices), triangles (uint32 x3, triangles),
// color (float32 x3, linear RGB, per triangle or per vertex).
struct MeshDesc {
  std::string name;
  std::string file;
  std::size_t vertices = 0, triangles = 0;
  bool face_colors = true;  // "color_domain": "face" or "point"
  Shading shading = Shading::emission;
};
struct MeshLayout {
  std::size_t positions = 0, triangles = 0, color = 0, total = 0;
};
MeshLayout mesh_layout(const MeshDesc& d);

// One shape instanced many times (arrows, cones). The instance file holds
// position, vector and color (float32 x3 each, instances); instance i puts the
// shape's origin at position[i] and its +z axis onto vector[i].
struct GlyphsDesc {
  std::string name;
  std::string file;
  std::size_t instances = 0;
  MeshDesc shape;
  Shading shading = Shading::emission;
};
struct GlyphsLayout {
  std::size_t position = 0, vector = 0, color = 0, total = 0;
};
GlyphsLayout glyphs_layout(std::size_t instances);

// An RGBA PNG (sRGB, straight alpha) drawn over the picture in the rectangle
// [x0, y0, x1, y1] (fractions of width and height from the top left).
struct OverlayDesc {
  std::string name;
  std::string file;
  std::array<double, 4> rect{0, 0, 1, 1};
};

// Illustration styles for every surface (tubes, meshes, glyphs, isosurfaces),
// computed from the shading normal N, the unit vector L towards `light` and E
// towards the eye, with C the surface's colour:
//   tone (Gooch, Gooch, Shirley & Cohen, "A non-photorealistic lighting model for
//   automatic technical illustration", SIGGRAPH 1998), unlit and shadowless:
//     w = (1 + N.L) / 2,  C' = w (warm + beta C) + (1 - w) (cool + alpha C)
//   silhouettes (seed 003, eq 3.6), after the tone or the diffuse light:
//     s = |N.E|^p,  C'' = s C' + (1 - s) silhouette_color
// Both are functions of the normal alone, so validation mode keeps them.
struct SurfaceStyle {
  bool tone = false;
  Rgb warm{0.4, 0.4, 0.0}, cool{0.0, 0.0, 0.4};  // the paper's yellow and blue
  double alpha = 0.2, beta = 0.6;                // the paper's values
  Vec3 light{0, 0, 1};                           // unit, towards the light
  bool silhouette = false;
  double silhouette_power = 2;                   // p: the larger, the wider the outline
  Rgb silhouette_color{0, 0, 0};
  bool any() const { return tone || silhouette; }
  // The tone colour of albedo c for a normal with n.l = n_dot_l.
  Rgb toned(const Rgb& c, double n_dot_l) const {
    const double w = 0.5 * (1 + n_dot_l);
    Rgb out;
    for (int k = 0; k < 3; ++k) out[k] = w * (warm[k] + beta * c[k]) + (1 - w) * (cool[k] + alpha * c[k]);
    return out;
  }
  // The silhouette weight s of eq 3.6 for n.e = n_dot_e.
  double edge_weight(double n_dot_e) const { return std::pow(std::fabs(n_dot_e), silhouette_power); }
};

struct RenderDesc {
  int width = 320, height = 240;
  Rgb background{0, 0, 0};
  int samples = 16;  // per pixel (Cycles samples; reference/POV-Ray AA use its square root)
  bool validation = true;
  // A transparent background (compositing, print layouts): every renderer writes
  // RGBA with straight alpha = 1 - the transmittance along the pixel's rays.
  bool transparent = false;
  // Seed 002's figures for paper: each finished picture has its colours inverted
  // (1 - the stored sRGB value), so dark backgrounds print white and bright
  // structures keep their contrast (red -> cyan, green -> magenta, blue -> yellow).
  bool print_inverted = false;
  // POV-Ray's df3 files of volumes hold 8, 16 or 32 bits per value: 8 bits halve
  // the files and band smooth volumes (a step of 1/255 of the value range), 32
  // bits match the float grids. Trace volumes and isosurfaces keep 16 at least.
  int df3_bits = 16;
  SurfaceStyle style;
};

struct Manifest {
  std::string scene_name = "scene";
  Bounds3 bounds{{0, 0, 0}, {1, 1, 1}};
  CameraDesc camera;
  std::vector<LightDesc> lights;
  RenderDesc render;
  std::vector<CurvesDesc> curves;
  std::vector<VolumeDesc> volumes;
  std::vector<TraceVolumeDesc> trace_volumes;
  std::vector<IsosurfaceDesc> isosurfaces;
  std::vector<MeshDesc> meshes;
  std::vector<GlyphsDesc> glyphs;
  std::vector<OverlayDesc> overlays;
};

// Writes manifest.json text (pretty-printed, stable key order).
std::string manifest_to_json(const Manifest& m);

// Reads and validates a manifest; throws InputError naming the file and key.
Manifest read_manifest(const std::filesystem::path& file);

// Data of one curves file, read back and checked against its layout.
struct CurvesData {
  std::vector<std::uint32_t> offsets;
  std::vector<float> positions;  // xyz per point
  std::vector<float> radius;
  std::vector<float> color;  // rgb per point
};
CurvesData read_curves_file(const std::filesystem::path& file, std::size_t curves, std::size_t points);

struct MeshData {
  std::vector<float> positions;        // xyz per vertex
  std::vector<std::uint32_t> triangles;  // 3 per triangle, each < vertices
  std::vector<float> color;            // rgb per triangle or vertex
};
MeshData read_mesh_file(const std::filesystem::path& file, const MeshDesc& d);

struct GlyphsData {
  std::vector<float> position, vector, color;  // xyz per instance
};
GlyphsData read_glyphs_file(const std::filesystem::path& file, std::size_t instances);

}  // namespace flowscene

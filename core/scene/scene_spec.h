// Scene files (TOML): what the user asks for. The plan turns a SceneSpec into the
// artifacts that its looks need and nothing else.
//
// This is the foundation subset (one field, named streamline sets, tube and
// density-volume looks, camera, light, render settings); docs/scene-files.md lists
// every key with its unit. Unknown keys are errors that name the file, the line and
// the nearest valid key.
#pragma once

#include "scene/manifest.h"
#include "shape/thick_line.h"
#include "trace/streamlines.h"

#include <filesystem>
#include <map>
#include <array>
#include <optional>
#include <string>
#include <vector>

namespace flowscene {

struct SeedingSpec {
  std::string type = "random";  // random | rake | evenly (Jobard-Lefer in 3D, trace/evenly_spaced.h)
  int count = 32;
  std::uint64_t rng_seed = 1;
  Bounds3 box{{0, 0, 0}, {1, 1, 1}};  // random: where seeds fall (world units)
  Point3 a{0, 0, 0}, b{1, 1, 1};      // rake: end points (world units)
  double d_sep = 0.05;                // evenly: separation between lines (world units)
  double d_test_ratio = 0.5;          // evenly: d_test / d_sep
  int max_lines = 100000;             // evenly
};

struct StreamlineSetSpec {
  std::string name;
  SeedingSpec seeding;
  TraceParams trace;
};

struct TubeLookSpec {
  std::string streamlines;  // name of a streamline set
  double radius = 0.005;    // world units
  std::string color_by = "speed";  // speed | constant
  std::string colormap = "viridis";
  Rgb color{0.8, 0.8, 0.8};  // linear RGB, for color_by = "constant"
};

// A volume of normalized speed: d = clamp((|v|/max|v| - low) / (1 - low), 0, 1),
// sparse where d = 0.
struct DensityLookSpec {
  double voxel_size = 1.0 / 64;  // world units
  double low = 0.3;              // fraction of the maximum speed that maps to d = 0
  Rgb emission_color{1.0, 0.45, 0.1};
  double emission = 4.0;    // emitted radiance per world unit at d = 1
  double absorption = 4.0;  // absorption coefficient per world unit at d = 1
  double step_voxels = 0.5;
  bool half_float = false;  // store values as 16-bit floats (half the file; ~3 significant digits)
};

// A volume of one scalar: a derived quantity of the field (field/derived_quantities.h)
// or a LIC texture (volume/lic.h), shown through a transfer function: t =
// (value - range[0]) / (range[1] - range[0]), opacity O(t) piecewise linear through
// `opacity` points (t, o), colour C(t) from the colormap; the exported table holds
// A = O and E = O * C (scene/manifest.h). Only voxels with A or E above 1e-4 are
// stored.
struct ScalarVolumeLookSpec {
  // a Quantity name, "lic", or a streamline density: "line_density" (curve length
  // per unit volume) or "tube_occupancy" (volume/streamline_density.h)
  std::string quantity = "vorticity_magnitude";
  std::string streamlines;  // line_density, tube_occupancy: the streamline set
  double radius = 0.02;     // line_density, tube_occupancy: kernel or tube radius, world units
  double voxel_size = 1.0 / 64;                  // world units
  std::string colormap = "viridis";
  std::optional<std::array<double, 2>> range;    // default: the data's extremes (symmetric for diverging maps)
  std::vector<std::array<double, 2>> opacity;    // (t, o) points; default: 0 -> 0, 1 -> 1 (|2t - 1| for diverging maps)
  std::vector<std::array<double, 4>> colors;     // (t, r, g, b) points, linear RGB: replaces the colormap
  double emission = 4.0;                         // radiance per world unit at E = 1
  double absorption = 4.0;                       // coefficient per world unit at A = 1
  double step_voxels = 0.5;
  bool half_float = false;  // store values as 16-bit floats
  // Seed 002's two attenuation models: "exponential" (emission and absorption per
  // world unit, Beer-Lambert by distance) or "per_cell" (per cell crossed, every
  // cell weighing the same whatever its size). On flowscene's uniform voxel
  // lattices per_cell is exponential with the coefficients divided by the voxel
  // size: exact for a ray crossing cells along an axis, equal on average otherwise.
  std::string attenuation = "exponential";
  // lic only
  double lic_length = 20;          // L, voxels each way
  std::string lic_kernel = "hann";  // box | hann
  std::string lic_noise = "white";  // white | sparse | multi_frequency
  double lic_mask = -1;             // keep voxels with |v| / max|v| >= lic_mask (< 0: all)
  // A colour bar of C(t) over the range with round ticks, titled (default: the quantity).
  bool color_bar = false;
  std::string title;
};

// A vector field as colour (seed 002): the chosen vector's magnitude through the
// opacity points (t = |w| / range), its direction through HLS about `axis`
// (shape/vector_color.h).
struct VectorVolumeLookSpec {
  std::string vector = "velocity";     // velocity | perturbation_velocity | vorticity
  std::optional<Vec3> axis;            // default: the estimated free stream (z if none)
  double voxel_size = 1.0 / 64;        // world units
  std::optional<double> max_magnitude; // t = |w| / max_magnitude; default: the data's maximum
  std::vector<std::array<double, 2>> opacity{{0.0, 0.0}, {1.0, 1.0}};
  double emission = 4.0, absorption = 4.0, step_voxels = 0.5;
};

// A trace volume (seed 003): the lines of a streamline set as thick lines of
// trace tuples (volume/trace_volume.h), shown through an appearance texture with
// an optional depth cue, speed transfer and clipping planes (scene/manifest.h,
// TraceVolumeDesc). Only the appearance keys change after export: the .vdb stays.
struct TraceVolumeLookSpec {
  std::string name;         // default trace_SET
  std::string streamlines;  // the medial lines
  double voxel_size = 1.0 / 128;  // world units
  ThickLineParams line;           // radius, segment_length, edge, end_fade, stripes, hash, normal
  std::string appearance = "lic"; // lic | streamtube | strokes | cones | an image file (relative to the scene)
  int appearance_slices = 1;      // slices side by side in an image file (3D textures)
  int appearance_size = 256;      // built-in textures: texels per slice side
  DepthCue cue = DepthCue::none;
  double k_diffuse = 1.0, shininess = 24, silhouette_power = 2;
  Rgb specular{0.4, 0.4, 0.4}, silhouette_color{0, 0, 0};
  Rgb warm{1.0, 0.8, 0.45}, cool{0.08, 0.12, 0.4};
  std::optional<std::array<double, 2>> speed_range;  // [tl, th] of fig 3.25 b, fractions of the maximum speed
  std::vector<std::array<double, 4>> clip_planes;      // keep a x + b y + c z + d >= 0 (world)
  double emission = 8, absorption = 8, step_voxels = 0.5;
  double param_shift = 0;  // delta of eq 3.4, units of the texture's v
  bool animate = false;    // with render --frames N: frame f shifts v by (f - 1) / N, one period over the animation
};

// An isosurface of a derived quantity (field/derived_quantities.h): the surface
// where the quantity, sampled on a lattice and interpolated trilinearly, equals
// the level (scene/manifest.h, IsosurfaceDesc). The level is given as a value or
// as a fraction of the way from the lattice's smallest to its largest value.
struct IsosurfaceLookSpec {
  std::string name;  // default iso_QUANTITY (made unique)
  std::string quantity = "speed";
  std::optional<double> level;           // in the quantity's units
  std::optional<double> level_fraction;  // in (0, 1): min + f (max - min)
  double voxel_size = 1.0 / 64;          // world units
  Rgb color{0.85, 0.55, 0.3};            // linear RGB
  double specular = 0.25, shininess = 40;  // Blinn-Phong highlight when lit
  double step_voxels = 0.5;              // the reference's march step
};

// Stream ribbons (shape/ribbon.h): a strip of `width` along each line of a
// streamline set, twisting with the streamwise vorticity, drawn as triangles.
struct RibbonLookSpec {
  std::string streamlines;
  double width = 0.02;  // world units
  bool twist = true;    // false: no twist (the rotation-minimizing frame)
  std::string color_by = "speed";  // speed | constant
  std::string colormap = "viridis";
  Rgb color{0.8, 0.8, 0.8};
};

// Thick-line bundles as geometry (seed 003, fig 3.11): each line of a streamline
// set becomes the satellite strips of its swept mask (shape/thick_line.h), drawn
// as thin tubes in every renderer.
struct BundleLookSpec {
  std::string streamlines;
  ThickLineParams line;            // radius R, mask_spacing, stripes, hash
  double strip_radius = 0;         // world units; 0: half the mask spacing, so strips touch
  std::string color_by = "stripe";  // stripe (the line's identifier) | speed | constant
  std::string colormap = "viridis";
  Rgb color{0.8, 0.8, 0.8};
};

// A plane through the domain: normal to `axis` (x, y or z) at world coordinate
// `position` (default: the domain's centre), or, beyond seed 001, through `origin`
// with any `normal`.
struct PlaneSpec {
  int axis = 2;  // 0, 1, 2; -1 when origin and normal are given
  std::optional<double> position;
  Point3 origin{0, 0, 0};
  Vec3 normal{0, 0, 1};
  // Moves along the normal through the domain with `render --frames N`: frame f of
  // N sits at (f - 1/2) / N of the domain's extent along the normal.
  bool animate = false;
};

// A cross-section (seed 001) coloured by a scalar: banded contours (exact band
// polygons) or smooth colour, with optional contour lines, outline and colour bar.
struct SectionLookSpec {
  std::string name;  // unique in the scene; default section_x / _y / _z / _plane, numbered when repeated
  PlaneSpec plane;
  std::string quantity = "speed";  // a Quantity name (field/derived_quantities.h)
  std::string colormap = "viridis";
  std::string coloring = "banded";  // banded | smooth
  int bands = 10;                   // equal bands over the range
  std::vector<double> levels;       // explicit interior contour levels, increasing (replace `bands`)
  std::optional<std::array<double, 2>> range;  // default: the section's extremes
  int resolution = 128;             // lattice cells along the longer side
  bool contour_lines = true;
  double line_radius = 0.0015;      // world units
  Rgb line_color{0.02, 0.02, 0.02};
  bool outline = true;
  Rgb outline_color{0.6, 0.6, 0.6};
  bool color_bar = true;
  std::string title;                // colour bar title; default the quantity
};

// An arrow plot on a plane (seed 001, sec. 3.4 c).
struct ArrowsLookSpec {
  std::string name;
  PlaneSpec plane;
  int nu = 12, nv = 12;     // arrows per in-plane direction (at least 2)
  double scale = 0;         // world length per unit |v|; 0: the longest arrow spans 0.9 of its cell
  double max_length = 0;    // world units; 0: no cap
  std::string color_by = "magnitude";  // magnitude | constant
  std::string colormap = "viridis";
  Rgb color{0.9, 0.9, 0.9};
  int sides = 12;           // facets around each arrow
};

// Cones along a streamline set, pointing downstream: direction cues every
// `spacing` of arc length.
struct LineArrowsLookSpec {
  std::string streamlines;
  double spacing = 0.15;  // world units of arc length
  double length = 0.03;   // world units
  double radius = 0.3;    // base radius as a fraction of the length
  std::string color_by = "speed";  // speed | constant
  std::string colormap = "viridis";
  Rgb color{0.9, 0.9, 0.9};
};

// The domain's 12 edges as thin tubes.
struct BoxLookSpec {
  double radius = 0.002;  // world units
  Rgb color{0.55, 0.55, 0.55};
};

struct SceneSpec {
  std::string name = "scene";
  std::string field = "builtin:tornado";
  std::vector<StreamlineSetSpec> streamlines;
  std::vector<TubeLookSpec> tubes;
  std::optional<DensityLookSpec> density;
  std::vector<ScalarVolumeLookSpec> scalar_volumes;
  std::vector<VectorVolumeLookSpec> vector_volumes;
  std::vector<TraceVolumeLookSpec> trace_volumes;
  std::vector<BundleLookSpec> bundles;
  std::vector<IsosurfaceLookSpec> isosurfaces;
  std::vector<RibbonLookSpec> ribbons;
  std::vector<SectionLookSpec> sections;
  std::vector<ArrowsLookSpec> arrows;
  std::vector<LineArrowsLookSpec> line_arrows;
  std::optional<BoxLookSpec> box;
  CameraDesc camera;
  std::vector<LightDesc> lights;
  RenderDesc render;
  // Animation: frame (1-based) of `frames`; 0 frames = a still (animated planes
  // stay where the scene puts them).
  int frame = 0, frames = 0;
  // Tubes keep only the points the image needs: Douglas-Peucker with a tolerance
  // of this many pixel footprints (shape/simplify.h); 0 keeps every point.
  double simplify_pixels = 0.25;
};

// Parses scene text; `source` names it in error messages (a path or "<demo>").
// Throws InputError with file:line and, for an unknown key, the nearest valid one.
SceneSpec parse_scene(const std::string& text, const std::string& source);
SceneSpec load_scene_file(const std::filesystem::path& file);

// The embedded scene that `flowscene demo` runs: the tornado with streamline tubes
// coloured by speed and a speed-density volume.
const std::string& demo_scene_text();

}  // namespace flowscene

#include "scene/build_scene.h"

#include "field/field_spec.h"
#include "render/color_bar.h"
#include "shape/colormap.h"
#include "shape/contour_bands.h"
#include "shape/section.h"
#include "trace/evenly_spaced.h"
#include "util/errors.h"
#include "trace/seeding.h"
#include "scene/plan.h"
#include "shape/transfer_function.h"
#include "shape/vector_color.h"
#include "volume/lic.h"
#include "volume/quantity_volume.h"
#include "shape/ribbon.h"
#include "field/curvilinear_grid.h"
#include "volume/speed_density.h"
#include "volume/streamline_density.h"

#include <tbb/parallel_for.h>

#include <algorithm>
#include <cmath>
#include <chrono>
#include <map>

namespace flowscene {

namespace {
class StageTimer {
 public:
  explicit StageTimer(std::vector<std::pair<std::string, double>>& out) : out_(out) {}
  void done(const std::string& stage) {
    auto now = std::chrono::steady_clock::now();
    out_.emplace_back(stage, std::chrono::duration<double>(now - start_).count());
    start_ = now;
  }

 private:
  std::vector<std::pair<std::string, double>>& out_;
  std::chrono::steady_clock::time_point start_ = std::chrono::steady_clock::now();
};

// A scalar volume look's values and keep flags, then its grid (voxel_lattice.h).
constexpr double scalar_volume_bytes = float_volume_bytes(4 + 1);

// A scalar_volume look: the quantity (or LIC) on its lattice, its range and
// transfer table, and the sparse grid of the voxels that change the image.
BuiltVolume build_scalar_volume(const Field& field, const ScalarVolumeLookSpec& look, const CurveSet* lines,
                                const ProgressCallback& progress) {
  BuiltVolume out;
  VoxelLattice lattice;
  std::vector<float> value;
  std::vector<unsigned char> keep;
  if (lines) {
    lattice = VoxelLattice::covering(field.bounds(), look.voxel_size, look.quantity + " volume", scalar_volume_bytes);
    const SplatMode mode = look.quantity == "line_density" ? SplatMode::line_density : SplatMode::tube_occupancy;
    value = splat_streamlines(*lines, lattice, look.radius, mode);
    keep.assign(value.size(), 1);
    out.normalization = look.quantity == "line_density"
                            ? "curve length per unit volume (world units^-2) of streamline set '" + look.streamlines +
                                  "', Wendland C2 kernel of radius " + std::to_string(look.radius) +
                                  " renormalized per sample, so the volume integral is the curves' length"
                            : "1 within " + std::to_string(look.radius) + " of a curve of streamline set '" +
                                  look.streamlines + "', else 0";
  } else if (look.quantity == "lic") {
    LicParams p;
    p.voxel_size = look.voxel_size;
    p.length_voxels = look.lic_length;
    p.kernel = look.lic_kernel == "box" ? LicKernel::box : LicKernel::hann;
    p.noise = look.lic_noise == "sparse"            ? LicNoise::sparse
              : look.lic_noise == "multi_frequency" ? LicNoise::multi_frequency
                                                    : LicNoise::white;
    p.mask_low = look.lic_mask;
    LicVolume lic = compute_volume_lic(field, p, progress);
    lattice = lic.lattice, value = std::move(lic.value), keep = std::move(lic.keep);
  } else {
    QuantityVolume q = sample_quantity_volume(field, parse_quantity(look.quantity), look.voxel_size, std::nullopt,
                                              progress, scalar_volume_bytes);
    if (const auto* curvilinear = dynamic_cast<const CurvilinearGrid*>(&field)) {
      out.resampling = measure_resampling_error(*curvilinear, q.lattice, q.value, q.valid, [&](Point3 p) {
        return evaluate_quantity(field, q.quantity, p, q.free_stream);
      });
      out.cell_quantity = q.quantity, out.free_stream = q.free_stream;
      out.per_cell = look.attenuation == "per_cell", out.voxel = q.lattice.voxel;
    }
    lattice = q.lattice, value = std::move(q.value), keep = std::move(q.valid);
  }
  bool any = false;
  double lo = 0, hi = 0;
  for (std::size_t n = 0; n < value.size(); ++n)
    if (keep[n]) {
      lo = any ? std::min(lo, double(value[n])) : value[n];
      hi = any ? std::max(hi, double(value[n])) : value[n];
      any = true;
    }
  if (look.range) {
    lo = (*look.range)[0], hi = (*look.range)[1];
  } else if (is_diverging_colormap(look.colormap)) {
    hi = std::max(std::fabs(lo), std::fabs(hi)), lo = -hi;
  }
  if (!(hi > lo)) hi = lo + 1;  // a constant field: any range shows it
  out.value_min = lo, out.value_max = hi;
  out.transfer = make_transfer_table(look.colormap, look.opacity.empty() ? default_opacity(look.colormap) : look.opacity,
                                     look.colors);
  out.emission = look.emission, out.absorption = look.absorption, out.step_voxels = look.step_voxels;
  if (look.attenuation == "per_cell") out.emission /= lattice.voxel, out.absorption /= lattice.voxel;

  // Keep the voxels whose emission or absorption shows; if the background value
  // (0, what inactive voxels read as) shows itself, every evaluated voxel stays.
  VolumeDesc d;
  d.value_min = lo, d.value_max = hi, d.transfer = out.transfer;
  auto shows = [&](double v) {
    const double t = d.normalized(v);
    const Rgb e = d.transfer.emission_at(t);
    return d.transfer.absorption_at(t) > 1e-4 || std::max({e[0], e[1], e[2]}) > 1e-4;
  };
  const bool keep_all = shows(0.0);
  out.grid = sparse_float_grid(lattice, value, out.name,
                               [&](std::size_t n, float v) { return keep[n] && (keep_all || shows(v)); });
  out.active_voxels = (long long)out.grid->activeVoxelCount();
  out.lattice_voxels = (long long)lattice.count();
  return out;
}

// A vector_volume look (seed 002): magnitude grid, HLS colour grid, legend.
BuiltVolume build_vector_volume(const Field& field, const VectorVolumeLookSpec& look) {
  BuiltVolume out;
  // The vectors (doubles), their flags, magnitudes, colours and keep flags, and
  // the two sparse grids: more than export adds later (both grids read back, df3s).
  const VoxelLattice lattice = VoxelLattice::covering(field.bounds(), look.voxel_size, "vector volume",
                                                      24 + 1 + 4 + 12 + 1 + sparse_float_bytes + sparse_vec3_bytes);
  const bool perturbation = look.vector == "perturbation_velocity", vorticity_of = look.vector == "vorticity";
  const Vec3 free_stream = estimate_free_stream(field);
  Vec3 axis = look.axis ? *look.axis : free_stream;
  if (!(length(axis) > 0)) axis = {0, 0, 1};
  const HlsMapping mapping = HlsMapping::about(axis);
  std::vector<Vec3> w(lattice.count());
  std::vector<unsigned char> valid(lattice.count(), 0);
  tbb::parallel_for(0, lattice.nz, [&](int k) {
    for (int j = 0; j < lattice.ny; ++j)
      for (int i = 0; i < lattice.nx; ++i) {
        const Point3 p = lattice.centre(i, j, k);
        const std::size_t n = lattice.index(i, j, k);
        const Sample s = field.sample(p);
        if (s.status != SampleStatus::ok) continue;
        if (vorticity_of) {
          auto J = velocity_gradient(field, p);
          if (!J) continue;
          w[n] = vorticity(*J);
        } else {
          w[n] = perturbation ? s.v - free_stream : s.v;
        }
        valid[n] = is_finite(w[n]) ? 1 : 0;
      }
  });
  double max_mag = 0;
  for (std::size_t n = 0; n < w.size(); ++n)
    if (valid[n]) max_mag = std::max(max_mag, length(w[n]));
  if (look.max_magnitude) max_mag = *look.max_magnitude;
  if (!(max_mag > 0)) max_mag = 1;
  out.value_min = 0, out.value_max = max_mag;
  out.transfer = make_transfer_table("gray", look.opacity);
  for (std::size_t i = 0; i < out.transfer.t.size(); ++i)  // E = A: white, scaled per voxel by its colour
    out.transfer.emission[i] = {out.transfer.absorption[i], out.transfer.absorption[i], out.transfer.absorption[i]};
  out.emission = look.emission, out.absorption = look.absorption, out.step_voxels = look.step_voxels;

  // Kept: evaluated voxels whose magnitude shows through the opacity points
  // (all of them when magnitude 0 itself shows).
  const bool keep_all = opacity_at(look.opacity, 0.0) > 1e-4;
  std::vector<float> magnitudes(w.size(), 0.0f);
  std::vector<openvdb::Vec3s> colors(w.size(), openvdb::Vec3s(0.0f));
  std::vector<unsigned char> keep(w.size(), 0);
  for (std::size_t n = 0; n < w.size(); ++n) {
    if (!valid[n]) continue;
    const double mag = length(w[n]);
    if (!keep_all && opacity_at(look.opacity, std::min(mag / max_mag, 1.0)) <= 1e-4) continue;
    const Rgb c = vector_hls_linear(w[n], mapping);
    magnitudes[n] = float(mag), colors[n] = openvdb::Vec3s(float(c[0]), float(c[1]), float(c[2])), keep[n] = 1;
  }
  auto magnitude = sparse_float_grid(lattice, magnitudes, "magnitude", [&](std::size_t n, float) { return keep[n] != 0; });
  auto color = sparse_vec3_grid(lattice, colors, keep, "color");
  out.grid = magnitude;
  out.color = color;
  out.legend = hls_legend(mapping, out.transfer);
  out.active_voxels = (long long)magnitude->activeVoxelCount();
  out.lattice_voxels = (long long)lattice.count();
  return out;
}

// Keeps the listed points (increasing indices) with their radius and colour, and
// the curves left with two or more of them: a single point (a seed where the flow
// stands still) has no tube to draw.
void keep_points(BuiltTubes& t, const std::vector<std::uint32_t>& kept) {
  CurveSet c;
  std::vector<float> radius;
  std::vector<Rgb> color;
  std::size_t k = 0;
  for (std::size_t curve = 0; curve < t.curves.curves(); ++curve) {
    const std::size_t first = k;
    while (k < kept.size() && kept[k] < t.curves.end(curve)) ++k;
    if (k - first < 2) continue;
    for (std::size_t n = first; n < k; ++n) {
      const std::uint32_t i = kept[n];
      c.positions.push_back(t.curves.positions[i]), c.arc_length.push_back(t.curves.arc_length[i]);
      c.speed.push_back(t.curves.speed[i]), c.time.push_back(t.curves.time[i]);
      radius.push_back(t.radius[i]), color.push_back(t.color[i]);
    }
    c.offsets.push_back(std::uint32_t(c.positions.size()));
    c.seeds.push_back(t.curves.seeds[curve]), c.termination.push_back(t.curves.termination[curve]);
    c.termination_start.push_back(t.curves.termination_start[curve]);
  }
  t.curves = std::move(c), t.radius = std::move(radius), t.color = std::move(color);
}


// Only the points the image needs (shape/simplify.h), or all of them.
void simplify_tubes(BuiltTubes& t, const SceneSpec& spec) {
  std::vector<std::uint32_t> kept;
  if (spec.simplify_pixels > 0) {
    kept = simplify_for_image(t.curves, spec.camera, spec.render.width, spec.simplify_pixels, t.simplified);
  } else {
    kept.resize(t.curves.points());
    for (std::size_t k = 0; k < kept.size(); ++k) kept[k] = std::uint32_t(k);
  }
  keep_points(t, kept);
}

// Where a plane look sits: its axis position (default the domain's centre) or
// origin, moved through the domain along its normal when animated.
SectionPlane resolve_plane(const PlaneSpec& p, const Bounds3& domain, int frame, int frames) {
  SectionPlane plane = p.axis >= 0 ? axis_plane(domain, p.axis, p.position.value_or(
                                                                      0.5 * (domain.min[p.axis] + domain.max[p.axis])))
                                   : SectionPlane{p.origin, p.normal};
  if (p.animate && frames > 0) {
    // The box's extent along the normal, from its corners.
    double lo = 1e300, hi = -1e300;
    for (int c = 0; c < 8; ++c) {
      const double d = dot(domain.corner(c) - Point3{0, 0, 0}, plane.normal);
      lo = std::min(lo, d), hi = std::max(hi, d);
    }
    const double target = lo + (hi - lo) * (frame - 0.5) / frames;
    plane.origin = plane.origin + plane.normal * (target - dot(plane.origin - Point3{0, 0, 0}, plane.normal));
  }
  return plane;
}

// A curve set drawn as thin tubes of one colour (contour lines, outlines, boxes).
BuiltTubes plain_tubes(const std::string& name, CurveSet curves, double radius, const Rgb& color) {
  BuiltTubes t;
  t.name = name;
  t.curves = std::move(curves);
  t.radius.assign(t.curves.points(), float(radius));
  t.color.assign(t.curves.points(), color);
  return t;
}

// Colour bar k of the scene: a column at the right, the next one left of it.
BuiltOverlay color_bar_overlay(const std::string& name, ColorBarSpec bar, const RenderDesc& render, int k) {
  const double x1 = 0.985 - 0.15 * k, x0 = x1 - 0.14, y0 = 0.08, y1 = 0.92;
  const int W = render.width, H = render.height;
  const int px0 = int(std::lround(x0 * W)), px1 = int(std::lround(x1 * W));
  const int py0 = int(std::lround(y0 * H)), py1 = int(std::lround(y1 * H));
  const Rgb& bg = render.background;
  const double luminance = 0.2126 * bg[0] + 0.7152 * bg[1] + 0.0722 * bg[2];
  bar.text_color = luminance < 0.25 ? Rgb{0.95, 0.95, 0.95} : Rgb{0.02, 0.02, 0.02};
  BuiltOverlay o;
  o.name = name;
  o.image = make_color_bar(bar, std::max(px1 - px0, 8), std::max(py1 - py0, 16));
  o.rect = {double(px0) / W, double(py0) / H, double(px0 + o.image.width) / W, double(py0 + o.image.height) / H};
  return o;
}

// Per point of a curve set: `color` when color_by is "constant", else the
// colormap over speed / max speed.
std::vector<Rgb> point_colors(const CurveSet& c, const std::string& color_by, const std::string& colormap,
                              const Rgb& color) {
  double max_speed = 0;
  for (double v : c.speed) max_speed = std::max(max_speed, v);
  std::vector<Rgb> colors(c.points());
  for (std::size_t k = 0; k < c.points(); ++k)
    colors[k] = color_by == "constant" ? color : colormap_linear(colormap, max_speed > 0 ? c.speed[k] / max_speed : 0.0);
  return colors;
}

BuiltIsosurface build_isosurface(const Field& field, const IsosurfaceLookSpec& look, const std::string& name,
                                 Shading shading, const ProgressCallback& progress) {
  // The values and flags, and make_isosurface_grid's inside, keep and stored arrays.
  constexpr double isosurface_bytes = float_volume_bytes(quantity_bytes_per_voxel + 1 + 1 + 4);
  QuantityVolume q =
      sample_quantity_volume(field, parse_quantity(look.quantity), look.voxel_size, std::nullopt, progress, isosurface_bytes);
  BuiltIsosurface out;
  out.name = name;
  out.value_min = q.min, out.value_max = q.max;
  const double level = look.level ? *look.level : q.min + *look.level_fraction * (q.max - q.min);
  out.grid = make_isosurface_grid(q.lattice, q.value, q.valid, level, name);
  out.desc.name = name;
  out.desc.grid = name;
  out.desc.level = level;
  out.desc.color = look.color;
  out.desc.shading = shading;
  out.desc.specular = look.specular, out.desc.shininess = look.shininess;
  out.desc.step_voxels = look.step_voxels;
  return out;
}

void build_sections(const Field& field, const SceneSpec& spec, BuiltScene& out) {
  const SurfaceLookNames names = surface_look_names(spec);
  int bars = int(out.overlays.size());
  for (std::size_t i = 0; i < spec.sections.size(); ++i) {
    const SectionLookSpec& look = spec.sections[i];
    const std::string& name = names.sections[i];
    const Quantity q = parse_quantity(look.quantity);
    const Vec3 free_stream = q == Quantity::perturbation_speed ? estimate_free_stream(field) : Vec3{};
    const SectionPlane plane = resolve_plane(look.plane, field.bounds(), spec.frame, spec.frames);
    const SectionGrid grid = sample_section(field, q, plane, look.resolution, free_stream);
    double lo, hi;
    grid.range(lo, hi);
    if (look.range) lo = (*look.range)[0], hi = (*look.range)[1];
    if (!look.levels.empty() && !look.range) lo = std::min(lo, look.levels.front()), hi = std::max(hi, look.levels.back());
    if (!(hi > lo)) hi = lo + 1;  // a constant (or empty) section: one band
    const std::vector<double> levels = look.levels.empty() ? equal_band_levels(lo, hi, look.bands) : look.levels;
    std::vector<Rgb> band_colors;
    for (int b = 0; b <= int(levels.size()); ++b)
      band_colors.push_back(colormap_linear(look.colormap, (b + 0.5) / double(levels.size() + 1)));
    auto smooth_color = [&](double v) { return colormap_linear(look.colormap, (v - lo) / (hi - lo)); };
    BuiltMesh mesh{name, look.coloring == "banded" ? banded_section_mesh(grid, levels, band_colors)
                                                   : smooth_section_mesh(grid, smooth_color)};
    out.meshes.push_back(std::move(mesh));
    if (look.contour_lines && !levels.empty())
      out.tubes.push_back(plain_tubes(name + "_contours", contour_lines(grid, levels), look.line_radius, look.line_color));
    if (look.outline)
      out.tubes.push_back(plain_tubes(name + "_outline", closed_polyline(grid.outline), 1.5 * look.line_radius,
                                      look.outline_color));
    if (look.color_bar) {
      ColorBarSpec bar;
      bar.title = look.title, bar.lo = lo, bar.hi = hi;
      if (look.coloring == "banded") bar.levels = levels, bar.band_colors = band_colors;
      bar.color_of = smooth_color;
      out.overlays.push_back(color_bar_overlay("colorbar_" + name, bar, spec.render, bars++));
    }
  }
  for (std::size_t i = 0; i < spec.arrows.size(); ++i) {
    const ArrowsLookSpec& look = spec.arrows[i];
    const SectionPlane plane = resolve_plane(look.plane, field.bounds(), spec.frame, spec.frames);
    auto color_of = [&](double m, double vmax) {
      return look.color_by == "constant" ? look.color : colormap_linear(look.colormap, vmax > 0 ? m / vmax : 0.0);
    };
    BuiltGlyphs g{names.arrows[i], arrow_shape(look.sides),
                  section_arrows(field, plane, {look.nu, look.nv, look.scale, look.max_length}, color_of)};
    out.glyphs.push_back(std::move(g));
  }
}

// A trace_volume look: thick lines voxelized with only the grids its appearance
// reads, and the texture.
BuiltTraceVolume build_trace_volume(const TraceVolumeLookSpec& look, const CurveSet& lines, const Bounds3& bounds,
                                    const SceneSpec& spec, const ProgressCallback& progress) {
  BuiltTraceVolume out;
  out.name = look.name;
  out.lines = (long long)lines.curves();
  if (is_builtin_appearance(look.appearance)) {
    out.appearance = builtin_appearance(look.appearance, look.line.stripes, look.appearance_size);
  } else {
    Image image = read_image(look.appearance);
    if (image.width % look.appearance_slices != 0)
      throw InputError(look.appearance, "", "image width " + std::to_string(image.width) + " is not a multiple of " +
                                                std::to_string(look.appearance_slices) + " slices");
    decode_srgb(image);
    out.appearance.image = std::move(image);
    out.appearance.slices = look.appearance_slices;
    out.appearance.stripes = look.line.stripes;
  }
  const LightDesc light = spec.lights.empty() ? LightDesc{} : spec.lights.front();
  ThickLineParams params = look.line;
  params.light = normalize(-light.direction);
  const TraceVolumeGrids which = trace_volume_grids(look);  // the plan's rule (scene/plan.h)
  // Sparse from the start: its memory follows the lines, not the lattice (docs/trace-volumes.md).
  const VoxelLattice lattice = VoxelLattice::covering(bounds, look.voxel_size, "trace volume", 0);
  out.volume = voxelize_trace_volume(lines, params, lattice, which, progress);

  TraceVolumeDesc& d = out.desc;
  d.name = look.name;
  if (which.trace_id2) d.trace_id2 = "trace_id2";
  if (which.normal) d.normal = "normal";
  if (which.speed) d.speed = "speed";
  d.slices = out.appearance.slices;
  d.param_shift = look.param_shift + (look.animate && spec.frames > 0 ? double(spec.frame - 1) / spec.frames : 0.0);
  d.param_shift -= std::floor(d.param_shift);
  d.emission = look.emission, d.absorption = look.absorption, d.step_voxels = look.step_voxels;
  d.cue = look.cue;
  d.light = params.light;
  d.k_diffuse = look.k_diffuse, d.specular = look.specular, d.shininess = look.shininess;
  d.silhouette_power = look.silhouette_power, d.silhouette_color = look.silhouette_color;
  d.warm = look.warm, d.cool = look.cool;
  d.speed_max = out.volume.max_speed > 0 ? out.volume.max_speed : 1.0;
  if (look.speed_range) d.speed_low = (*look.speed_range)[0], d.speed_high = (*look.speed_range)[1];
  d.clip_planes = look.clip_planes;
  return out;
}

std::vector<Point3> make_seeds(const SeedingSpec& s) {
  if (s.type == "rake") return seed_rake(s.a, s.b, s.count);
  return seed_random_box(s.box, s.count, s.rng_seed);
}
}  // namespace

BuiltScene build_scene(const SceneSpec& spec, const ProgressCallback& progress) {
  plan_scene(spec);  // refuses a scene whose looks would overwrite each other's files, before any work
  BuiltScene out;
  StageTimer timer(out.stage_seconds);
  std::shared_ptr<const Field> field = load_field(parse_field_spec(spec.field));
  out.field = field;
  out.bounds = field->bounds();
  timer.done("field");

  // Each streamline set that some look uses is traced once.
  std::map<std::string, std::pair<CurveSet, TraceStats>> traced;
  auto curves_of = [&](const std::string& name) -> const std::pair<CurveSet, TraceStats>& {
    auto it = traced.find(name);
    if (it != traced.end()) return it->second;
    auto set = std::find_if(spec.streamlines.begin(), spec.streamlines.end(),
                            [&](const auto& s) { return s.name == name; });
    TraceStats stats;
    CurveSet c;
    if (set->seeding.type == "evenly") {
      EvenlySpacedParams placement;
      placement.d_sep = set->seeding.d_sep, placement.d_test_ratio = set->seeding.d_test_ratio;
      placement.max_lines = set->seeding.max_lines;
      c = trace_evenly_spaced(*field, set->trace, placement, &stats, progress);
    } else {
      c = trace_streamlines(*field, make_seeds(set->seeding), set->trace, &stats, progress);
    }
    return traced.emplace(name, std::make_pair(std::move(c), stats)).first->second;
  };
  for (const auto& tube : spec.tubes) {
    BuiltTubes built;
    built.name = tube.streamlines;
    const auto& [curves, stats] = curves_of(tube.streamlines);
    built.curves = curves, built.stats = stats;
    const CurveSet& c = built.curves;
    built.radius.assign(c.points(), float(tube.radius));
    built.color = point_colors(c, tube.color_by, tube.colormap, tube.color);
    simplify_tubes(built, spec);
    out.tubes.push_back(std::move(built));
  }
  for (const auto& look : spec.scalar_volumes)  // line densities trace here too, so the stage times stay honest
    if (!look.streamlines.empty()) curves_of(look.streamlines);
  for (const auto& look : spec.trace_volumes) curves_of(look.streamlines);
  for (const auto& look : spec.bundles) {
    const CurveSet& medial = curves_of(look.streamlines).first;
    ThickLineBundle bundle = make_thick_line_bundle(medial, look.line);
    const std::vector<int> stripes = curve_stripes(medial, look.line);
    double max_speed = 0;
    for (double v : medial.speed) max_speed = std::max(max_speed, v);
    BuiltTubes t;
    t.name = "bundle_" + look.streamlines;
    t.curves = std::move(bundle.strips);
    t.radius.assign(t.curves.points(), float(look.strip_radius));
    t.color.resize(t.curves.points());
    for (std::size_t c = 0; c < t.curves.curves(); ++c)
      for (std::size_t k = t.curves.begin(c); k < t.curves.end(c); ++k)
        t.color[k] = look.color_by == "stripe"  ? stripe_color(stripes[bundle.medial[c]], look.line.stripes)
                     : look.color_by == "speed" ? colormap_linear(look.colormap, max_speed > 0 ? t.curves.speed[k] / max_speed : 0.0)
                                                : look.color;
    simplify_tubes(t, spec);
    out.tubes.push_back(std::move(t));
  }
  const SurfaceLookNames surface_names = surface_look_names(spec);
  for (std::size_t i = 0; i < spec.line_arrows.size(); ++i) {
    const LineArrowsLookSpec& look = spec.line_arrows[i];
    const CurveSet& c = curves_of(look.streamlines).first;
    const std::vector<Rgb> colors = point_colors(c, look.color_by, look.colormap, look.color);
    out.glyphs.push_back({surface_names.line_arrows[i], cone_shape(12, look.radius),
                          arrows_along_curves(c, colors, look.spacing, look.length)});
  }
  for (std::size_t i = 0; i < spec.ribbons.size(); ++i) {
    const RibbonLookSpec& look = spec.ribbons[i];
    const CurveSet& c = curves_of(look.streamlines).first;
    const std::vector<Rgb> colors = point_colors(c, look.color_by, look.colormap, look.color);
    out.meshes.push_back({surface_names.ribbons[i], make_stream_ribbons(*field, c, colors, {look.width, look.twist}).mesh});
  }
  timer.done("trace");

  build_sections(*field, spec, out);
  if (spec.box) out.tubes.push_back(plain_tubes("box", box_edges(out.bounds), spec.box->radius, spec.box->color));
  if (!spec.sections.empty() || !spec.arrows.empty() || spec.box) timer.done("sections");

  if (spec.density) {
    out.density = make_speed_density(*field, {spec.density->voxel_size, spec.density->low});
    out.density->setSaveFloatAsHalf(spec.density->half_float);
    if (progress) progress("volume", 1.0);
  }
  const auto names = volume_look_names(spec);
  for (const auto& look : spec.scalar_volumes) {
    const bool from_lines = look.quantity == "line_density" || look.quantity == "tube_occupancy";
    BuiltVolume v = build_scalar_volume(*field, look, from_lines ? &curves_of(look.streamlines).first : nullptr, progress);
    v.grid->setSaveFloatAsHalf(look.half_float);
    v.name = names[out.volumes.size()];  // the plan's names (scene/plan.h)
    v.grid->setName(v.name);
    if (look.color_bar) {
      ColorBarSpec bar;
      bar.title = look.title, bar.lo = v.value_min, bar.hi = v.value_max;
      bar.color_of = [&look, lo = v.value_min, hi = v.value_max](double x) {
        const double t = (x - lo) / (hi - lo);
        return look.colors.empty() ? colormap_linear(look.colormap, t) : color_at(look.colors, t);
      };
      out.overlays.push_back(color_bar_overlay("colorbar_" + v.name, bar, spec.render, int(out.overlays.size())));
    }
    out.volumes.push_back(std::move(v));
  }
  for (const auto& look : spec.vector_volumes) {
    BuiltVolume v = build_vector_volume(*field, look);
    v.name = names[out.volumes.size()];
    v.grid->setName(v.name);
    v.color->setName(v.name + "_color");
    v.legend_png = "legend_" + v.name + ".png";
    out.volumes.push_back(std::move(v));
  }
  timer.done("volume");
  for (std::size_t i = 0; i < spec.isosurfaces.size(); ++i)
    out.isosurfaces.push_back(build_isosurface(*field, spec.isosurfaces[i], surface_names.isosurfaces[i],
                                               spec.render.validation ? Shading::emission : Shading::diffuse, progress));
  if (!spec.isosurfaces.empty()) timer.done("isosurface");
  for (const auto& look : spec.trace_volumes)
    out.trace_volumes.push_back(build_trace_volume(look, curves_of(look.streamlines).first, out.bounds, spec, progress));
  if (!spec.trace_volumes.empty()) timer.done("trace volume");
  return out;
}

}  // namespace flowscene

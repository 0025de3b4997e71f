#include "render/trace_volume_render.h"

#include "io/vdb_file.h"
#include "render/emission_absorption.h"
#include "shape/appearance_texture.h"
#include "shape/colormap.h"
#include "util/errors.h"

#include <tbb/parallel_for.h>

#if defined(__SSE2__)
#include <emmintrin.h>  // the x86-64 baseline
#endif

#include <algorithm>
#include <array>
#include <bit>
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <cstring>
#include <limits>
#include <map>
#include <optional>

namespace flowscene {

TraceVolumeMarcher::TraceVolumeMarcher(const std::filesystem::path& dir, const TraceVolumeDesc& desc)
    : desc_(desc), full_step_(desc.absorption, 0.0) {
  const std::string path = (dir / desc.file).string();
  const std::vector<std::string> names = {desc.alpha, desc.trace_id, desc.trace_param, desc.trace_id2, desc.speed, desc.normal};
  const std::vector<openvdb::GridBase::Ptr> grids = read_grids_in_parallel(path, names);
  auto float_grid = [&](std::size_t i) {
    if (names[i].empty()) return openvdb::FloatGrid::Ptr();
    auto g = openvdb::gridPtrCast<openvdb::FloatGrid>(grids[i]);
    if (!g) throw InputError(path, "grid '" + names[i] + "'", "not a float grid");
    return g;
  };
  const auto alpha = float_grid(0), id = float_grid(1), param = float_grid(2), id2 = float_grid(3), speed = float_grid(4);
  if (!alpha || !id || !param) throw InputError(path, "trace volume '" + desc.name + "'", "needs its alpha, trace_id and trace_param grids");
  openvdb::Vec3SGrid::Ptr normal;
  if (!desc.normal.empty()) {
    normal = openvdb::gridPtrCast<openvdb::Vec3SGrid>(grids[5]);
    if (!normal) throw InputError(path, "grid '" + desc.normal + "'", "not a Vec3 float grid");
  }
  if (alpha->transform().mapType() != openvdb::math::UniformScaleTranslateMap::mapType() &&
      alpha->transform().mapType() != openvdb::math::ScaleTranslateMap::mapType())
    throw InputError(path, "grid '" + desc.alpha + "'", "a trace volume needs axis-aligned uniform voxels");

  openvdb::CoordBBox bbox = id->evalActiveVoxelBoundingBox();  // the lines and their shell
  if (bbox.empty()) bbox = openvdb::CoordBBox(openvdb::Coord(0), openvdb::Coord(0));
  bbox.expand(1);
  const openvdb::Coord dim = bbox.dim();
  if (double(dim.x()) * dim.y() * dim.z() > double(1 << 28))
    throw InputError(path, "grid '" + desc.alpha + "'", "more than 2^28 voxels in its active box");
  DenseVolume& dv = alpha_;
  dv.nx = dim.x(), dv.ny = dim.y(), dv.nz = dim.z();
  dv.voxel = alpha->voxelSize()[0];
  dv.origin = alpha->indexToWorld(bbox.min().asVec3d());
  copy_to_dense(*alpha, bbox, dv.values);
  box_min_ = bbox.min();
  if (normal) normal_ = LeafTable<openvdb::Vec3SGrid>(normal, bbox);
  // A block shows when any voxel its samples read has coverage.
  dv.flag_blocks_where_any([](float v) { return v > 0; });
  dv.find_clear_runs();
  const openvdb::Vec3d lo = alpha->indexToWorld(bbox.min().asVec3d()), hi = alpha->indexToWorld(bbox.max().asVec3d());
  box_ = {{lo.x(), lo.y(), lo.z()}, {hi.x(), hi.y(), hi.z()}};
  full_step_ = OpacityStepTable(desc.absorption, dv.voxel * desc.step_voxels);

  const std::filesystem::path texture_path = dir / desc.appearance;
  Image texture = read_image(texture_path);
  if (texture.width % desc.slices != 0)
    throw InputError(texture_path.string(), "", "width is not a multiple of " + std::to_string(desc.slices) + " slices");
  decode_srgb(texture);
  // The tuple is read once per voxel, here: the tables (and the grids) go after.
  LeafTable<openvdb::FloatGrid> id_table(id, bbox), param_table(param, bbox), id2_table, speed_table;
  if (id2) id2_table = LeafTable<openvdb::FloatGrid>(id2, bbox);
  if (speed) speed_table = LeafTable<openvdb::FloatGrid>(speed, bbox);
  bake_looks(texture_path.string(), texture, id, param, id_table, param_table, id2_table, speed_table);
}

void TraceVolumeMarcher::bake_looks(const std::string& texture_path, const Image& texture, const openvdb::FloatGrid::Ptr& id_grid,
                                    const openvdb::FloatGrid::Ptr& param_grid, const LeafTable<openvdb::FloatGrid>& id,
                                    const LeafTable<openvdb::FloatGrid>& param, const LeafTable<openvdb::FloatGrid>& id2,
                                    const LeafTable<openvdb::FloatGrid>& speed) {
  const TraceVolumeDesc& d = desc_;
  // Each channel's range over the texture: bilinear blends stay inside it. The
  // opacity's starts at 0, so that a hidden look is 0 exactly (q = 0).
  double lo[4], hi[4];
  for (int c = 0; c < 4; ++c) lo[c] = c == 3 ? 0.0 : HUGE_VAL, hi[c] = c == 3 ? 0.0 : -HUGE_VAL;
  for (std::size_t i = 0; i < texture.rgba.size(); ++i) {
    const double x = texture.rgba[i];
    if (!std::isfinite(x)) {
      const std::size_t texel = i / 4;
      throw InputError(texture_path, "texel (" + std::to_string(texel % std::size_t(texture.width)) + ", " +
                                         std::to_string(texel / std::size_t(texture.width)) + ")", "holds a NaN or infinite value");
    }
    lo[i % 4] = std::min(lo[i % 4], x), hi[i % 4] = std::max(hi[i % 4], x);
  }
  for (int c = 0; c < 4; ++c) {
    if (!(lo[c] <= hi[c])) lo[c] = hi[c] = 0;  // an empty texture
    range_.lo[c] = lo[c], range_.step[c] = (hi[c] - lo[c]) / 65535.0;
  }
  // Single precision from here: 16-bit levels need no more, and a run of voxels'
  // footprints, or a texel's four channels, then go as vectors.
  Rgba4 lo_f, scale_f;
  for (int c = 0; c < 4; ++c) lo_f[c] = float(lo[c]), scale_f[c] = hi[c] > lo[c] ? float(65535.0 / (hi[c] - lo[c])) : 0.0f;
  const AppearanceSampler appearance(texture, d.slices);
  // A block's tuples, in arrays.
  struct Tuples {
    float u[512], v[512], w[512], speed[512];
  };
  auto read_tuples = [&](std::size_t b, unsigned count, Tuples& t) {
    for (unsigned o = 0; o < count; ++o) {
      const LeafIndex n{b, o};
      t.u[o] = id[n], t.v[o] = param[n], t.w[o] = id2.empty() ? 0.5f : id2[n], t.speed[o] = speed.empty() ? 0.0f : speed[n];
    }
  };
  // Which tuples of a run show. One with a NaN or infinite entry (a grid from
  // elsewhere) shows nothing: the texture would be indexed with undefined
  // integers. It is then set to 0, which indexes it safely. (v + param_shift is
  // finite exactly when both are: a float added to a finite double cannot reach
  // the double's overflow.) The finite tests go on the floats' exponent bits,
  // which the compiler vectorizes; the speed test is rare.
  const bool shift_finite = std::isfinite(d.param_shift);
  auto finite_bits = [](float x) {
    std::uint32_t b;
    std::memcpy(&b, &x, sizeof b);
    return (b & 0x7f800000u) != 0x7f800000u;
  };
  auto shows = [&](Tuples& t, unsigned first, int n, bool* show) {
    for (int o = 0; o < n; ++o)
      show[o] = finite_bits(t.u[first + o]) & finite_bits(t.v[first + o]) & finite_bits(t.w[first + o]) & shift_finite;
    for (int o = 0; o < n; ++o) {
      const unsigned i = first + unsigned(o);
      if (!show[o]) {
        t.u[i] = t.v[i] = t.w[i] = 0;
        continue;
      }
      if (!speed.empty()) {  // the opacity transfer on speed (fig 3.25 b)
        const double s = t.speed[i] / d.speed_max;
        if (s < d.speed_low || s > d.speed_high) show[o] = false;
      }
    }
  };
  auto pack = [&](const std::array<float, 4>& rgba) {
    PackedLook out{{0, 0, 0, 0}};  // shows nothing
    // In levels of each channel's range, clamped to [0, 65535], plus a half:
    // rounded below. The four channels at once.
    Rgba4 level = (load4(rgba.data()) - lo_f) * scale_f;
#if defined(__SSE2__)
    // maxps and minps are the clamp's selects for every finite level (the texels
    // are finite); -0 becomes +0, the same level after the half is added.
    level = Rgba4(_mm_min_ps(_mm_max_ps(__m128(level), _mm_setzero_ps()), _mm_set1_ps(65535.0f)));
#else
    level = level < 0.0f ? 0.0f : level;
    level = level > 65535.0f ? 65535.0f : level;
#endif
    level += 0.5f;
#if defined(__SSE2__)
    // Truncated to 0..65535, then to 16 bits: SSE2's pack saturates signed words,
    // so the levels are packed 32768 lower and shifted back.
    const __m128i bias = _mm_set1_epi32(32768);
    const __m128i words = _mm_packs_epi32(_mm_sub_epi32(_mm_cvttps_epi32(__m128(level)), bias), bias);
    // Opacity 0 (or below half a level) shows nothing: all four words cleared by
    // a mask, not a branch. The strokes' texels are transparent at random, which
    // a branch on the opacity cannot predict (with it, that look's bake took 45 %
    // longer than the lic look's).
    const __m128 opacity = _mm_shuffle_ps(__m128(level), __m128(level), _MM_SHUFFLE(3, 3, 3, 3));
    const __m128i visible = _mm_castps_si128(_mm_cmpge_ps(opacity, _mm_set1_ps(1.0f)));
    const __m128i q = _mm_xor_si128(words, _mm_set1_epi16(std::int16_t(0x8000)));
    _mm_storel_epi64(reinterpret_cast<__m128i*>(out.q), _mm_and_si128(q, visible));
#else
    if (!(level[3] >= 1.0f)) return out;  // opacity 0 (or below half a level)
    for (int c = 0; c < 4; ++c) out.q[c] = std::uint16_t(level[c]);
#endif
    return out;
  };
  // v repeats with period 1: only the shift's fraction matters (and it fits a float).
  const float v_shift = float(d.param_shift - std::floor(d.param_shift));
  // The looks of a block's first `count` voxels (its tuples are read first: the
  // looks may be written over them). Runs of 64 find their texels together and
  // fetch them ahead: a voxel's texels are anywhere in the texture, its line's
  // identifier picks the stripe. A run's looks go to the bytes at out(first), in
  // order (a run never crosses a block's halves); copied, as they may lie in a
  // grid's float buffer.
  auto bake_block = [&](std::size_t b, unsigned count, const auto& out) {
    constexpr int run = 64;
    Tuples t;
    AppearanceSampler::Footprints<run> f;
    bool show[run];
    read_tuples(b, count, t);
    for (unsigned first = 0; first < count; first += run) {
      const int n = int(std::min<unsigned>(run, count - first));
      shows(t, first, n, show);
      for (int o = n; o < run; ++o) t.u[first + o] = t.v[first + o] = t.w[first + o] = 0;  // (only when count < 512)
      appearance.footprints(t.u + first, t.v + first, t.w + first, v_shift, f);
      for (int o = 0; o < n; ++o)
        if (show[o]) appearance.prefetch(f, o);
      std::byte* looks = out(first);
      for (int o = 0; o < n; ++o) {
        const PackedLook p = show[o] ? pack(appearance.blend(f, o)) : PackedLook{{0, 0, 0, 0}};
        std::memcpy(looks + sizeof(PackedLook) * unsigned(o), &p, sizeof p);
      }
    }
  };

  // Where each block's halves go: the two grids' leaf buffers where both hold the
  // block in a leaf (distinct leaves: an instanced grid shares its parent's), else a
  // block of the marcher's own. A block whose tuple grids all hold tiles there has
  // one look, packed once; each look depends on its voxel alone, so any thread
  // count gives the same bytes.
  layout_ = id.layout();
  places_ = BlockPlaces(layout_, box_min_, openvdb::Coord(alpha_.nx, alpha_.ny, alpha_.nz));
  const std::size_t blocks = layout_.count();
  auto leaf_buffers = [&](openvdb::FloatGrid& grid) {
    std::vector<std::byte*> out(blocks, nullptr);
    for (auto leaf = grid.tree().beginLeaf(); leaf; ++leaf)
      if (const auto b = layout_.block_at(leaf->origin())) out[*b] = reinterpret_cast<std::byte*>(leaf->buffer().data());
    return out;
  };
  const std::vector<std::byte*> id_leaves = leaf_buffers(*id_grid), param_leaves = leaf_buffers(*param_grid);
  auto has_leaf = [](const LeafTable<openvdb::FloatGrid>& t, std::size_t b) { return !t.empty() && t.block_has_leaf(b); };
  std::vector<std::byte*> halves(2 * blocks, nullptr);
  std::vector<std::size_t> baked;  // the blocks packed voxel by voxel
  std::map<std::uint64_t, std::size_t> uniform_block;  // a packed look's block in own_looks_
  for (std::size_t b = 0; b < blocks; ++b) {
    std::byte*& lower = halves[2 * b];
    std::byte*& upper = halves[2 * b + 1];
    if (id_leaves[b] && param_leaves[b] && id_leaves[b] != param_leaves[b]) {
      lower = id_leaves[b], upper = param_leaves[b];
      baked.push_back(b);
      continue;
    }
    std::size_t own = own_looks_.size();
    if (has_leaf(id, b) || has_leaf(param, b) || has_leaf(id2, b) || has_leaf(speed, b)) {
      own_looks_.emplace_back(std::size_t(512));
      baked.push_back(b);
    } else {  // one look: a tile's or the background's, shared by the blocks that have it
      PackedLook p;
      bake_block(b, 1, [&](unsigned) { return reinterpret_cast<std::byte*>(&p); });
      const auto [at, fresh] = uniform_block.try_emplace(std::bit_cast<std::uint64_t>(p), own);
      if (fresh) own_looks_.emplace_back(std::size_t(512), p);
      own = at->second;
    }
    lower = reinterpret_cast<std::byte*>(own_looks_[own].data()), upper = lower + 256 * sizeof(PackedLook);
  }
  static_assert(sizeof(PackedLook) * 256 == sizeof(float) * 512, "a half of a block's looks fills a leaf's buffer");
  tbb::parallel_for(tbb::blocked_range<std::size_t>(0, baked.size(), 16), [&](const auto& r) {
    for (std::size_t l = r.begin(); l < r.end(); ++l) {
      const std::size_t b = baked[l];
      static_assert(256 % 64 == 0, "a run of 64 looks lies in one half");
      bake_block(b, 512, [&](unsigned first) {
        return halves[2 * b + (first >> 8)] + sizeof(PackedLook) * (first & 255);
      });
    }
  });
  look_halves_.assign(halves.begin(), halves.end());
  look_storage_[0] = id_grid, look_storage_[1] = param_grid;
}

TraceVolumeMarcher::VoxelLook TraceVolumeMarcher::look_at(const LeafIndex& n, Vec3 eye, bool colour_too) const {
  const TraceVolumeDesc& d = desc_;
  VoxelLook look = plain_look(n, colour_too);
  if (!(look.opacity > 0) || !colour_too) return look;
  Rgb& colour = look.colour;
  const Rgb C = colour;
  if (d.cue == DepthCue::none || normal_.empty()) return look;
  const openvdb::Vec3s nv = normal_[n];
  const Vec3 N = normalize(Vec3{nv.x(), nv.y(), nv.z()});
  if (!is_finite(N)) return look;
  const double nl = std::max(0.0, dot(N, d.light));
  switch (d.cue) {
    case DepthCue::lighting: {  // eq 3.5
      const double nh = std::max(0.0, dot(N, normalize(d.light + eye)));
      const double spec = std::pow(nh, d.shininess);
      for (int k = 0; k < 3; ++k) colour[k] = C[k] * d.k_diffuse * nl + d.specular[k] * spec;
      break;
    }
    case DepthCue::silhouette: {  // eq 3.6
      const double f = std::pow(std::fabs(dot(N, eye)), d.silhouette_power);
      for (int k = 0; k < 3; ++k) colour[k] = C[k] * f + d.silhouette_color[k] * (1 - f);
      break;
    }
    case DepthCue::tone:  // eq 3.7
      for (int k = 0; k < 3; ++k) colour[k] = d.warm[k] * C[k] * nl + d.cool[k] * (1 - nl);
      break;
    case DepthCue::none: break;
  }
  return look;
}

TraceVolumeMarcher::Ray::Ray(const TraceVolumeMarcher& volume, Point3 o, Vec3 d, double t_max, double step_voxels)
    : volume_(&volume), o_(o), d_(d), eye_(-d) {
  double t0 = 0, t1 = t_max;
  if (!clip_ray(volume.box_, o, d, t0, t1)) return;  // the cursor has no steps
  const DenseVolume& dv = volume.alpha_;
  const double step = dv.voxel * (step_voxels > 0 ? step_voxels : volume.desc_.step_voxels);
  const Vec3 io{(o.x - dv.origin.x()) / dv.voxel, (o.y - dv.origin.y()) / dv.voxel, (o.z - dv.origin.z()) / dv.voxel};
  // Midpoint rule at t0 + s * step, as the other volumes (DenseVolume::MarchCursor).
  cursor_ = dv.begin_march(io, d / dv.voxel, t0, t1, step);
}

void TraceVolumeMarcher::Ray::advance(double t_limit, double& transmittance, Rgb& radiance) {
  volume_->take<false>(*this, t_limit, transmittance, radiance);
}

template <bool shadow>
void TraceVolumeMarcher::take(Ray& ray, double t_limit, double& transmittance_out, Rgb& radiance_out) const {
  const DenseVolume& dv = alpha_;
  // Without a depth cue a look is decoded here, not in a call.
  const bool plain = shadow || desc_.cue == DepthCue::none || normal_.empty();
  // The sums in locals, written back once: through the references every sample
  // stored them, as the ray's look (or anything) might have been one of them.
  double transmittance = transmittance_out;
  Rgb radiance = radiance_out;
  // The ray's last look, and what the samples read of the manifest, in locals too:
  // the march then holds them in registers.
  int last[3] = {ray.last_[0], ray.last_[1], ray.last_[2]};
  VoxelLook look = ray.look_;
  const bool clipped = !desc_.clip_planes.empty();
  const double full_dt = full_step_.dt, emission = desc_.emission;
  dv.march_until(
      ray.cursor_, t_limit, [&] { return transmittance > 1e-4; },
      [&](double tm, double dt, double x, double y, double z, bool inside) {
        // The nearest voxel holds the tuple (the voxelizer gives the voxels around a
        // line its tuple too, so this never reads the background).
        // (An interior block's samples, most of them, have their nearest voxel inside.)
        if (!inside && !(x > -0.5 && y > -0.5 && z > -0.5)) return;  // lround would give -1 (rejected below it)
        const int i = int(x + 0.5), j = int(y + 0.5), k = int(z + 0.5);  // rounding, for x > -1/2
        if (!inside && (i >= dv.nx || j >= dv.ny || k >= dv.nz)) return;
        // Samples half a voxel apart share their nearest voxel about every other
        // time: its look is kept until the nearest voxel changes. A look is one
        // read (baked at load), the trilinear alpha eight: a sample whose look is
        // transparent shows nothing whatever its coverage, and its alpha is not
        // read (the strokes' tails: 16.4 M of that look's 37.6 M samples).
        if (!(i == last[0] && j == last[1] && k == last[2])) {
          const LeafIndex n = places_(i, j, k);
          look = plain ? plain_look(n, !shadow) : look_at(n, ray.eye_, !shadow);
          last[0] = i, last[1] = j, last[2] = k;
        }
        if (!(look.opacity > 0)) return;
        const double alpha = inside ? dv.sample_inside(x, y, z) : dv.sample(x, y, z);
        if (!(alpha > 0)) return;
        double a = alpha * look.opacity;
        if (clipped) {
          const Point3 p = ray.o_ + ray.d_ * tm;
          for (const auto& c : desc_.clip_planes)  // volume culling (sec. 3.6)
            if (c[0] * p.x + c[1] * p.y + c[2] * p.z + c[3] < 0) a = 0;
        }
        if (!(a > 0)) return;
        const double f = shadow ? 0.0 : emission * a;
        if (dt == full_dt && a <= 1) return full_step_.step(a, f, look.colour, transmittance, radiance);
        const Rgb& colour = look.colour;
        emit_and_absorb(desc_.absorption * a, Rgb{f * colour[0], f * colour[1], f * colour[2]}, dt, transmittance, radiance);
      });
  transmittance_out = transmittance, radiance_out = radiance;
  std::copy(last, last + 3, ray.last_), ray.look_ = look;
}

void TraceVolumeMarcher::attenuate(Point3 o, Vec3 d, double t_max, double step_voxels, double& transmittance) const {
  Ray ray(*this, o, d, t_max, step_voxels);
  Rgb nothing{0, 0, 0};  // a shadow ray emits nothing: e is 0, so this stays 0
  take<true>(ray, std::numeric_limits<double>::infinity(), transmittance, nothing);
}

}  // namespace flowscene

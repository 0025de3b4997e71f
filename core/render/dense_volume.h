// A float grid's region as a dense array with per-block visibility flags: the
// reference ray caster's fast path for the volumes flowscene writes (uniform,
// axis-aligned voxels).
#pragma once

#include "util/large_page_allocator.h"
#include "util/vec3.h"

#include <openvdb/openvdb.h>
#include <tbb/parallel_for.h>

#include <algorithm>
#include <cmath>
#include <cstddef>
#include <vector>

namespace flowscene {

// Ray-box slab test: narrows [t0, t1] to the part of o + t d inside box; false
// when the ray misses it.
inline bool clip_ray(const Bounds3& box, Point3 o, Vec3 d, double& t0, double& t1) {
  for (int a = 0; a < 3; ++a) {
    const double inv = 1.0 / d[a];
    double ta = (box.min[a] - o[a]) * inv, tb = (box.max[a] - o[a]) * inv;
    if (ta > tb) std::swap(ta, tb);
    t0 = std::max(t0, ta);
    t1 = std::min(t1, tb);
    if (t0 > t1) return false;
  }
  return true;
}

// Every voxel of `box` as an accessor would read it, into `out` (x fastest,
// already sized to the box): the background, then each active tile's value over
// its part of the box, then every leaf's stored values (active or not), the leaves
// copied in parallel, each by one task. A sparse grid costs its leaves, not the
// box's voxel count. (Inactive tiles are taken to hold the background, as every
// grid flowscene writes does.)
template <typename GridT, typename Array>
void copy_to_dense(const GridT& grid, const openvdb::CoordBBox& box, Array& out) {
  const openvdb::Coord dim = box.dim();
  auto index_of = [&](const openvdb::Coord& ijk) {
    const openvdb::Coord q = ijk - box.min();
    return std::size_t(q.x()) + std::size_t(dim.x()) * (std::size_t(q.y()) + std::size_t(dim.y()) * std::size_t(q.z()));
  };
  std::fill(out.begin(), out.end(), grid.background());
  auto tiles = grid.cbeginValueOn();
  tiles.setMaxDepth(GridT::ValueOnCIter::LEAF_DEPTH - 1);  // tiles only: leaf voxels below
  for (auto it = tiles; it; ++it) {
    openvdb::CoordBBox tile_box = it.getBoundingBox();
    tile_box.intersect(box);
    if (tile_box.empty()) continue;
    for (auto ijk = tile_box.begin(); ijk; ++ijk) out[index_of(*ijk)] = *it;
  }
  std::vector<const typename GridT::TreeType::LeafNodeType*> leaves;
  for (auto leaf = grid.tree().cbeginLeaf(); leaf; ++leaf) leaves.push_back(leaf.getLeaf());
  tbb::parallel_for(std::size_t(0), leaves.size(), [&](std::size_t l) {
    const auto& leaf = *leaves[l];
    if (!box.hasOverlap(leaf.getNodeBoundingBox())) return;
    for (openvdb::Index offset = 0; offset < leaf.SIZE; ++offset) {
      const openvdb::Coord ijk = leaf.offsetToGlobalCoord(offset);
      if (box.isInside(ijk)) out[index_of(ijk)] = leaf.getValue(offset);
    }
  });
}

// A float grid's active region (padded by one voxel) as a dense array, with the
// range of values per 8^3 block. Sampling is then a trilinear lookup instead of a
// walk down the tree, and a block over whose values the transfer table shows
// nothing is crossed in one jump: seed 000's early rejection of empty regions,
// which OpenVDB's HDDA does on the tree itself.
struct DenseVolume {
  static constexpr int block = 8;
  openvdb::Vec3d origin;  // world position of dense index (0, 0, 0)
  double voxel = 1;
  int nx = 0, ny = 0, nz = 0, bx = 0, by = 0, bz = 0;
  std::vector<float, LargePageAllocator<float>> values;  // huge pages: a ray crosses many z-slices
  std::vector<openvdb::Vec3s> colors;  // per voxel, when the volume has a colour grid on the same lattice
  std::vector<unsigned char> shows;  // per block: can a sample in it be visible?
  bool background_shows = false;     // does the value outside the array show?
  float outside = 0.0f;              // what the grid reads outside the array (its background)

  float at(int i, int j, int k) const {
    if (i < 0 || j < 0 || k < 0 || i >= nx || j >= ny || k >= nz) return outside;
    return values[std::size_t(i) + std::size_t(nx) * (std::size_t(j) + std::size_t(ny) * std::size_t(k))];
  }
  // Trilinear at dense index position (x, y, z) of value(i, j, k): voxel centres
  // at integers, as OpenVDB's BoxSampler.
  template <typename Value>
  static double trilinear(double x, double y, double z, const Value& value) {
    const int i = int(std::floor(x)), j = int(std::floor(y)), k = int(std::floor(z));
    const double fx = x - i, fy = y - j, fz = z - k;
    auto lerp = [](double a, double b, double f) { return a + f * (b - a); };
    const double c00 = lerp(value(i, j, k), value(i + 1, j, k), fx);
    const double c10 = lerp(value(i, j + 1, k), value(i + 1, j + 1, k), fx);
    const double c01 = lerp(value(i, j, k + 1), value(i + 1, j, k + 1), fx);
    const double c11 = lerp(value(i, j + 1, k + 1), value(i + 1, j + 1, k + 1), fx);
    return lerp(lerp(c00, c10, fy), lerp(c01, c11, fy), fz);
  }
  double sample(double x, double y, double z) const {
    const int i = int(std::floor(x)), j = int(std::floor(y)), k = int(std::floor(z));
    if (i >= 0 && j >= 0 && k >= 0 && i + 1 < nx && j + 1 < ny && k + 1 < nz) {
      // All eight corners inside: read them by stride, no bounds checks (the same
      // arithmetic as trilinear(), so the same values).
      const std::size_t sy = std::size_t(nx), sz = std::size_t(nx) * std::size_t(ny);
      const float* p = &values[std::size_t(i) + sy * (std::size_t(j) + std::size_t(ny) * std::size_t(k))];
      const double fx = x - i, fy = y - j, fz = z - k;
      auto lerp = [](double a, double b, double f) { return a + f * (b - a); };
      const double c00 = lerp(p[0], p[1], fx), c10 = lerp(p[sy], p[sy + 1], fx);
      const double c01 = lerp(p[sz], p[sz + 1], fx), c11 = lerp(p[sy + sz], p[sy + sz + 1], fx);
      return lerp(lerp(c00, c10, fy), lerp(c01, c11, fy), fz);
    }
    return trilinear(x, y, z, [&](int a, int b, int c) { return double(at(a, b, c)); });
  }
  // sample() for positions whose eight corners are known to lie in the array.
  double sample_inside(double x, double y, double z) const {
    const int i = int(x), j = int(y), k = int(z);  // x, y, z >= 0: truncation is floor
    const std::size_t sy = std::size_t(nx), sz = std::size_t(nx) * std::size_t(ny);
    const float* p = &values[std::size_t(i) + sy * std::size_t(j) + sz * std::size_t(k)];
    const double fx = x - i, fy = y - j, fz = z - k;
    auto lerp = [](double a, double b, double f) { return a + f * (b - a); };
    const double c00 = lerp(p[0], p[1], fx), c10 = lerp(p[sy], p[sy + 1], fx);
    const double c01 = lerp(p[sz], p[sz + 1], fx), c11 = lerp(p[sy + sz], p[sy + sz + 1], fx);
    return lerp(lerp(c00, c10, fy), lerp(c01, c11, fy), fz);
  }
  // Is the block holding (x, y, z) surrounded by blocks on every side? Samples
  // that belong to it, even rounded a voxel astray, then read inside the array.
  bool block_interior(double x, double y, double z) const {
    const int i = int(std::floor(x)) / block, j = int(std::floor(y)) / block, k = int(std::floor(z)) / block;
    // Rounded past its far face, a sample's corners reach voxel (i + 1) block + 1.
    return x >= block && y >= block && z >= block && (i + 1) * block + 2 <= nx && (j + 1) * block + 2 <= ny &&
           (k + 1) * block + 2 <= nz;
  }
  openvdb::Vec3s color_at(int i, int j, int k) const {
    if (i < 0 || j < 0 || k < 0 || i >= nx || j >= ny || k >= nz) return openvdb::Vec3s(0.0f);
    return colors[std::size_t(i) + std::size_t(nx) * (std::size_t(j) + std::size_t(ny) * std::size_t(k))];
  }
  openvdb::Vec3s sample_color(double x, double y, double z) const {
    openvdb::Vec3s out;
    for (int c = 0; c < 3; ++c)
      out[c] = float(trilinear(x, y, z, [&](int i, int j, int k) { return double(color_at(i, j, k)[c]); }));
    return out;
  }
  // Sets the block flags: a block shows when `shows_value` holds for a voxel its
  // samples read (its own and the next one on each axis).
  template <typename Predicate>
  void flag_blocks_where_any(const Predicate& shows_value) {
    bx = (nx + block - 1) / block, by = (ny + block - 1) / block, bz = (nz + block - 1) / block;
    shows.assign(std::size_t(bx) * by * bz, 0);
    tbb::parallel_for(0, bz, [&](int bk) {
      for (int bj = 0; bj < by; ++bj)
        for (int bi = 0; bi < bx; ++bi) {
          bool any = false;
          for (int k = bk * block; k <= bk * block + block && !any; ++k)
            for (int j = bj * block; j <= bj * block + block && !any; ++j)
              for (int i = bi * block; i <= bi * block + block && !any; ++i) any = shows_value(at(i, j, k));
          shows[std::size_t(bi) + std::size_t(bx) * (bj + std::size_t(by) * bk)] = any ? 1 : 0;
        }
    });
  }
  bool block_shows(double x, double y, double z) const {
    const int i = int(std::floor(x)) / block, j = int(std::floor(y)) / block, k = int(std::floor(z)) / block;
    if (x < 0 || y < 0 || z < 0 || i >= bx || j >= by || k >= bz) return background_shows;
    return shows[std::size_t(i) + std::size_t(bx) * (std::size_t(j) + std::size_t(by) * std::size_t(k))] != 0;
  }
  // The midpoint-rule samples of the ray io + t id (dense index space) over
  // [t0, t1): step s covers [t0 + s step, min(t0 + (s + 1) step, t1)), its sample
  // at the middle. Visits the samples in blocks that show, block by block, as
  // visit(tm, dt, x, y, z, inside) (inside: the block is interior, sample_inside()
  // may read it), while keep_going() holds; steps stay at t0 + s step whatever is
  // skipped, so skipping changes no sample.
  template <typename KeepGoing, typename Visit>
  void march_shown(const Vec3& io, const Vec3& id, double t0, double t1, double step, const KeepGoing& keep_going,
                   const Visit& visit) const {
    long long count = (long long)std::ceil((t1 - t0) / step);  // steps that start before t1
    while (count > 0 && !(t0 + double(count - 1) * step < t1)) --count;
    while (t0 + double(count) * step < t1) ++count;
    auto at = [&](long long s, double& dt, double& x, double& y, double& z) {
      const double t = t0 + double(s) * step;
      dt = std::min(step, t1 - t);
      const double tm = t + 0.5 * dt;
      x = io.x + id.x * tm, y = io.y + id.y * tm, z = io.z + id.z * tm;
      return tm;
    };
    for (long long s = 0; s < count && keep_going();) {
      double dt, x, y, z;
      at(s, dt, x, y, z);
      const double exit = block_exit(io, id, x, y, z);
      // The first step whose midpoint lies past this block.
      long long end = exit < 1e300 ? (long long)std::ceil((exit - t0) / step - 0.5) : count;
      end = std::clamp(end, s + 1, count);
      if (!block_shows(x, y, z)) {
        s = end;
        continue;
      }
      const bool inside = block_interior(x, y, z);
      for (; s < end && keep_going(); ++s) {
        const double tm = at(s, dt, x, y, z);
        visit(tm, dt, x, y, z, inside);
      }
    }
  }
  // Where the ray io + t id (dense index space) leaves the block holding (x, y, z):
  // its t, or 1e300 for a ray that never does.
  double block_exit(const Vec3& io, const Vec3& id, double x, double y, double z) const {
    const double b[3] = {std::floor(std::floor(x) / block) * block, std::floor(std::floor(y) / block) * block,
                         std::floor(std::floor(z) / block) * block};
    const double q[3] = {io.x, io.y, io.z}, v[3] = {id.x, id.y, id.z};
    double exit = 1e300;
    for (int a = 0; a < 3; ++a)
      if (v[a] != 0) exit = std::min(exit, ((v[a] > 0 ? b[a] + block : b[a]) - q[a]) / v[a]);
    return exit;
  }
};

}  // namespace flowscene

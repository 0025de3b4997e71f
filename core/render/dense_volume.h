// A float grid's region as a dense array with per-block visibility flags: the
// reference ray caster's fast path for the volumes flowscene writes (uniform,
// axis-aligned voxels).
#pragma once

#include "util/double_pair.h"
#include "util/floor_int.h"
#include "util/large_page_allocator.h"
#include "util/vec3.h"

#include <openvdb/openvdb.h>
#include <tbb/parallel_for.h>

#include <algorithm>
#include <cassert>
#include <cmath>
#include <cstddef>
#include <limits>
#include <optional>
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

// Every voxel of `box` as an accessor would read it, into `out` (x fastest, sized
// here to the box): the background, then each active tile's value over its part
// of the box, then every leaf's stored values (active or not). The background is
// written and the leaves copied in parallel, so fresh pages are faulted in by
// every core (LargePageAllocator arrays are not zeroed by resize()). A sparse grid
// costs its leaves, not the box's voxel count. (Inactive tiles are taken to hold
// the background, as every grid flowscene writes does.)
template <typename GridT, typename Array>
void copy_to_dense(const GridT& grid, const openvdb::CoordBBox& box, Array& out) {
  const openvdb::Coord dim = box.dim();
  const std::size_t nx = std::size_t(dim.x()), nxy = nx * std::size_t(dim.y()), count = nxy * std::size_t(dim.z());
  auto index_of = [&](const openvdb::Coord& ijk) {
    const openvdb::Coord q = ijk - box.min();
    return std::size_t(q.x()) + nx * std::size_t(q.y()) + nxy * std::size_t(q.z());
  };
  out.resize(count);
  const auto background = grid.background();
  tbb::parallel_for(tbb::blocked_range<std::size_t>(0, count, std::size_t(1) << 16), [&](const auto& r) {
    std::fill(out.begin() + std::ptrdiff_t(r.begin()), out.begin() + std::ptrdiff_t(r.end()), background);
  });
  auto tiles = grid.cbeginValueOn();
  tiles.setMaxDepth(GridT::ValueOnCIter::LEAF_DEPTH - 1);  // tiles only: leaf voxels below
  for (auto it = tiles; it; ++it) {
    openvdb::CoordBBox tile_box = it.getBoundingBox();
    tile_box.intersect(box);
    if (tile_box.empty()) continue;
    for (auto ijk = tile_box.begin(); ijk; ++ijk) out[index_of(*ijk)] = *it;
  }
  using Leaf = typename GridT::TreeType::LeafNodeType;
  std::vector<const Leaf*> leaves;
  for (auto leaf = grid.tree().cbeginLeaf(); leaf; ++leaf) leaves.push_back(leaf.getLeaf());
  tbb::parallel_for(std::size_t(0), leaves.size(), [&](std::size_t l) {
    const Leaf& leaf = *leaves[l];
    const openvdb::CoordBBox leaf_box = leaf.getNodeBoundingBox();
    if (!box.hasOverlap(leaf_box)) return;
    if (box.isInside(leaf_box)) {
      // A whole leaf: its values run z fastest (offset x*64 + y*8 + z), the array's x fastest.
      const std::size_t base = index_of(leaf_box.min());
      for (openvdb::Index x = 0; x < Leaf::DIM; ++x)
        for (openvdb::Index y = 0; y < Leaf::DIM; ++y) {
          const std::size_t row = base + x + nx * y;
          const openvdb::Index first = (x << (2 * Leaf::LOG2DIM)) + (y << Leaf::LOG2DIM);
          for (openvdb::Index z = 0; z < Leaf::DIM; ++z) out[row + nxy * z] = leaf.getValue(first + z);
        }
      return;
    }
    for (openvdb::Index offset = 0; offset < leaf.SIZE; ++offset) {
      const openvdb::Coord ijk = leaf.offsetToGlobalCoord(offset);
      if (box.isInside(ijk)) out[index_of(ijk)] = leaf.getValue(offset);
    }
  });
}

// Nearest-voxel reads of a grid straight from its leaves, without a dense copy:
// one pointer per 8^3 block of a box (in the grid's index space) to the block's
// 512 values, z fastest as a leaf stores them. Blocks without a leaf point at
// their tile's value or the background, expanded once, so a read never branches.
// Holds the grid, whose leaves it points into.
struct LeafIndex {
  std::size_t block;
  unsigned offset;
};

// The 8^3 blocks over a box (in a grid's index space), x fastest, and where a
// voxel lies in them: tables built over the same box agree on it.
struct BlockLayout {
  openvdb::Coord lo{0}, n{0};  // the first block's index (voxel / 8), blocks per axis
  BlockLayout() = default;
  explicit BlockLayout(const openvdb::CoordBBox& box)
      : lo(box.min().x() >> 3, box.min().y() >> 3, box.min().z() >> 3),
        n((box.max().x() >> 3) - lo.x() + 1, (box.max().y() >> 3) - lo.y() + 1, (box.max().z() >> 3) - lo.z() + 1) {}
  std::size_t count() const { return std::size_t(n.x()) * std::size_t(n.y()) * std::size_t(n.z()); }
  // Voxel ijk (inside the box): its block and its offset in it, z fastest as a leaf stores it.
  LeafIndex where(int i, int j, int k) const {
    const std::size_t b = std::size_t((i >> 3) - lo.x()) +
                          std::size_t(n.x()) * (std::size_t((j >> 3) - lo.y()) + std::size_t(n.y()) * std::size_t((k >> 3) - lo.z()));
    return {b, unsigned((i & 7) << 6 | (j & 7) << 3 | (k & 7))};
  }
  // The block whose first voxel is `origin`, or none outside the box.
  std::optional<std::size_t> block_at(const openvdb::Coord& origin) const {
    const int x = (origin.x() >> 3) - lo.x(), y = (origin.y() >> 3) - lo.y(), z = (origin.z() >> 3) - lo.z();
    if (x < 0 || y < 0 || z < 0 || x >= n.x() || y >= n.y() || z >= n.z()) return std::nullopt;
    return std::size_t(x) + std::size_t(n.x()) * (std::size_t(y) + std::size_t(n.y()) * std::size_t(z));
  }
  // The blocks' voxels, as a box.
  openvdb::CoordBBox voxels() const {
    return openvdb::CoordBBox(openvdb::Coord(lo.x() * 8, lo.y() * 8, lo.z() * 8),
                              openvdb::Coord((lo.x() + n.x()) * 8 - 1, (lo.y() + n.y()) * 8 - 1, (lo.z() + n.z()) * 8 - 1));
  }
};

// BlockLayout::where for the voxels first + (i, j, k) of a box, as per-axis
// tables: block = x + y + z terms, offset = x | y | z bits. Six reads of small
// tables instead of 64-bit index arithmetic, for a ray marcher that looks a voxel
// up at every other sample.
class BlockPlaces {
 public:
  BlockPlaces() = default;
  BlockPlaces(const BlockLayout& layout, const openvdb::Coord& first, const openvdb::Coord& dim) {
    const std::size_t stride[3] = {1, std::size_t(layout.n.x()), std::size_t(layout.n.x()) * std::size_t(layout.n.y())};
    const unsigned shift[3] = {6, 3, 0};  // a leaf's offset runs z fastest
    for (int a = 0; a < 3; ++a) {
      axis_[a].resize(std::size_t(dim[a]));
      for (int i = 0; i < dim[a]; ++i) {
        const int v = first[a] + i;
        axis_[a][std::size_t(i)] = {std::size_t((v >> 3) - layout.lo[a]) * stride[a], unsigned(v & 7) << shift[a]};
      }
    }
  }
  LeafIndex operator()(int i, int j, int k) const {
    const Axis &x = axis_[0][std::size_t(i)], &y = axis_[1][std::size_t(j)], &z = axis_[2][std::size_t(k)];
    return {x.block + y.block + z.block, x.offset | y.offset | z.offset};
  }

 private:
  struct Axis {
    std::size_t block;
    unsigned offset;
  };
  std::vector<Axis> axis_[3];
};

template <typename GridT>
class LeafTable {
 public:
  using Value = typename GridT::ValueType;
  using Leaf = typename GridT::TreeType::LeafNodeType;
  static constexpr int dim = int(Leaf::DIM);
  static_assert(Leaf::LOG2DIM == 3, "8^3 leaves");

  LeafTable() = default;
  // Moves keep the blocks' pointers valid (the buffers move with their vectors); a
  // copy's would point into the original.
  LeafTable(const LeafTable&) = delete;
  LeafTable& operator=(const LeafTable&) = delete;
  LeafTable(LeafTable&&) noexcept = default;
  LeafTable& operator=(LeafTable&&) noexcept = default;
  LeafTable(typename GridT::ConstPtr grid, const openvdb::CoordBBox& box) : grid_(std::move(grid)), layout_(box) {
    constant_.push_back(std::vector<Value>(Leaf::SIZE, grid_->background()));
    blocks_.assign(layout_.count(), constant_[0].data());
    leaf_.assign(layout_.count(), 0);
    std::vector<const Leaf*> leaves;
    for (auto leaf = grid_->tree().cbeginLeaf(); leaf; ++leaf) leaves.push_back(leaf.getLeaf());
    // A grid opened with delayed loading (io::File's default; flowscene's own reader
    // reads whole) loads a leaf when a value is first read: in parallel here.
    std::vector<const Value*> first(leaves.size());
    tbb::parallel_for(std::size_t(0), leaves.size(), [&](std::size_t l) { first[l] = &leaves[l]->getFirstValue(); });
    for (std::size_t l = 0; l < leaves.size(); ++l)
      if (const auto b = layout_.block_at(leaves[l]->origin())) blocks_[*b] = first[l], leaf_[*b] = 1;
    // Tiles of leaf size or larger (active or not) over the box's blocks.
    auto tiles = grid_->cbeginValueAll();
    tiles.setMaxDepth(GridT::ValueAllCIter::LEAF_DEPTH - 1);
    for (auto it = tiles; it; ++it) {
      if (*it == grid_->background()) continue;
      openvdb::CoordBBox t = it.getBoundingBox();
      t.intersect(layout_.voxels());
      if (t.empty()) continue;
      constant_.push_back(std::vector<Value>(Leaf::SIZE, *it));
      for (int z = t.min().z() >> 3; z <= t.max().z() >> 3; ++z)
        for (int y = t.min().y() >> 3; y <= t.max().y() >> 3; ++y)
          for (int x = t.min().x() >> 3; x <= t.max().x() >> 3; ++x)
            if (const auto b = layout_.block_at(openvdb::Coord(x << 3, y << 3, z << 3))) blocks_[*b] = constant_.back().data();
    }
  }

  // Where voxel ijk (inside the box) is found: its block and its offset in it.
  LeafIndex where(int i, int j, int k) const { return layout_.where(i, j, k); }
  const Value& operator[](const LeafIndex& w) const { return blocks_[w.block][w.offset]; }
  bool empty() const { return !grid_; }
  const BlockLayout& layout() const { return layout_; }
  // Block b's 512 values, and whether a leaf holds them (else they are all one
  // tile's value or the background).
  const Value* block_values(std::size_t b) const { return blocks_[b]; }
  bool block_has_leaf(std::size_t b) const { return leaf_[b] != 0; }

 private:
  typename GridT::ConstPtr grid_;
  BlockLayout layout_;
  std::vector<const Value*> blocks_;
  std::vector<unsigned char> leaf_;           // per block: does a leaf hold it?
  std::vector<std::vector<Value>> constant_;  // the background's and the tiles' blocks
};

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
  // Per block: its chessboard distance, in blocks, to the nearest block that does
  // not show or is not interior (interior_block), blocks off the array included;
  // 0 for such a block itself, at most max_clear. From find_clear_runs(); empty
  // until then (the march then takes every block on its own).
  std::vector<unsigned char> clear;
  static constexpr int max_clear = 15;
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
    const int i = floor_int(x), j = floor_int(y), k = floor_int(z);
    const double fx = x - i, fy = y - j, fz = z - k;
    auto lerp = [](double a, double b, double f) { return a + f * (b - a); };
    const double c00 = lerp(value(i, j, k), value(i + 1, j, k), fx);
    const double c10 = lerp(value(i, j + 1, k), value(i + 1, j + 1, k), fx);
    const double c01 = lerp(value(i, j, k + 1), value(i + 1, j, k + 1), fx);
    const double c11 = lerp(value(i, j + 1, k + 1), value(i + 1, j + 1, k + 1), fx);
    return lerp(lerp(c00, c10, fy), lerp(c01, c11, fy), fz);
  }
  double sample(double x, double y, double z) const {
    const int i = floor_int(x), j = floor_int(y), k = floor_int(z);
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
  // The ray marchers' inner loop: the corners go as pairs of doubles, a row's
  // two voxels loaded at once and the lerps two at a time.
  // Each lerp is a + f (b - a) on the same values as sample()'s, so the bits are too.
  double sample_inside(double x, double y, double z) const {
    using Pair = DoublePair;
    const int i = int(x), j = int(y), k = int(z);  // x, y, z >= 0: truncation is floor
    const std::size_t sy = std::size_t(nx), sz = std::size_t(nx) * std::size_t(ny);
    const float* p = &values[std::size_t(i) + sy * std::size_t(j) + sz * std::size_t(k)];
    const double fx = x - i, fy = y - j, fz = z - k;
    const Pair r00 = load_double_pair(p), r10 = load_double_pair(p + sy), r01 = load_double_pair(p + sz),
               r11 = load_double_pair(p + sy + sz);
    // (c00, c01) and (c10, c11): the rows' first voxels against their second ones.
    // (Built lane by lane, which GCC makes the same two unpacks a shuffle builtin
    // would, and which Clang compiles too.)
    const Pair a0 = Pair{r00[0], r01[0]}, a1 = Pair{r00[1], r01[1]};
    const Pair b0 = Pair{r10[0], r11[0]}, b1 = Pair{r10[1], r11[1]};
    const Pair c0 = a0 + fx * (a1 - a0), c1 = b0 + fx * (b1 - b0);
    const Pair e = c0 + fy * (c1 - c0);  // (z = k, z = k + 1)
    return e[0] + fz * (e[1] - e[0]);
  }
  // Is block (i, j, k) surrounded by blocks on every side? Samples that belong to
  // it, even rounded a voxel astray, then read inside the array. (A block on the
  // array's first or last layer never is.)
  bool interior_block(int i, int j, int k) const {
    // Rounded past its far face, a sample's corners reach voxel (i + 1) block + 1.
    return i >= 1 && j >= 1 && k >= 1 && (i + 1) * block + 2 <= nx && (j + 1) * block + 2 <= ny &&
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
  // Fills `clear` from `shows` (call it whenever `shows` is set). The distance is
  // separable: a pass per axis takes, along each line, the least over its blocks
  // of max(offset, the distance so far).
  void find_clear_runs() {
    const int n[3] = {bx, by, bz};
    auto index = [&](int i, int j, int k) { return std::size_t(i) + std::size_t(bx) * (std::size_t(j) + std::size_t(by) * std::size_t(k)); };
    clear.assign(shows.size(), 0);
    if (clear.empty()) return;
    std::vector<unsigned char> d(shows.size());
    for (int k = 0; k < bz; ++k)
      for (int j = 0; j < by; ++j)
        for (int i = 0; i < bx; ++i) {
          const std::size_t b = index(i, j, k);
          d[b] = shows[b] && interior_block(i, j, k) ? max_clear : 0;
        }
    // Axis a's pass: d = min over the line's blocks b' of max(|b - b'|, d(b')).
    // (The blocks off the array need no term: the first and last on each line are
    // not interior, so they are 0.)
    for (int a = 0; a < 3; ++a) {
      const int len = n[a];
      std::vector<unsigned char> line(static_cast<std::size_t>(len)), out(static_cast<std::size_t>(len));
      const int m0 = a == 0 ? by : bx, m1 = a == 2 ? by : bz;
      for (int u = 0; u < m0; ++u)
        for (int v = 0; v < m1; ++v) {
          auto at = [&](int w) {
            return a == 0 ? index(w, u, v) : a == 1 ? index(u, w, v) : index(u, v, w);
          };
          for (int w = 0; w < len; ++w) line[std::size_t(w)] = d[at(w)];
          for (int w = 0; w < len; ++w) {
            int best = line[std::size_t(w)];
            for (int o = 1; o < best; ++o) {
              if (w - o >= 0) best = std::min(best, std::max(o, int(line[std::size_t(w - o)])));
              if (w + o < len) best = std::min(best, std::max(o, int(line[std::size_t(w + o)])));
            }
            out[std::size_t(w)] = (unsigned char)best;
          }
          for (int w = 0; w < len; ++w) d[at(w)] = out[std::size_t(w)];
        }
    }
    clear = std::move(d);
  }
  // The block holding (x, y, z), whose floors are (fi, fj, fk): its index in
  // `shows` and `clear`, or -1 off the array.
  std::ptrdiff_t block_index(double x, double y, double z, int fi, int fj, int fk) const {
    const int i = fi / block, j = fj / block, k = fk / block;
    if (x < 0 || y < 0 || z < 0 || i >= bx || j >= by || k >= bz) return -1;
    return std::ptrdiff_t(i) + std::ptrdiff_t(bx) * (std::ptrdiff_t(j) + std::ptrdiff_t(by) * std::ptrdiff_t(k));
  }
  bool block_shows(double x, double y, double z) const {
    const std::ptrdiff_t b = block_index(x, y, z, floor_int(x), floor_int(y), floor_int(z));
    return b < 0 ? background_shows : shows[std::size_t(b)] != 0;
  }
  // A ray's midpoint-rule samples through the array, in pieces. The ray is io + t id
  // (dense index space) over [t0, t1): step s covers [t0 + s step, min(t0 + (s + 1)
  // step, t1)), its sample at the middle. march_until() visits the samples in
  // blocks that show, block by block, as visit(tm, dt, x, y, z, inside) (inside:
  // the block is interior, sample_inside() may read it), while keep_going()
  // holds; steps stay at t0 + s step whatever is skipped, so skipping changes no
  // sample. The cursor stops before any step and goes on from there, so that the
  // raycaster can take the steps of the volumes a ray crosses in depth order;
  // taken to t_limit = infinity in one call it visits the whole march.
  struct MarchCursor {
    Vec3 io, id;
    double t0 = 0, t1 = 0, step = 1;
    // Whole step s has its midpoint at t0 + (s + 1/2) step, position first + s
    // advance: a conversion, three products and three sums a sample, from s alone,
    // so whatever is skipped or wherever the march is cut, a sample lands where it would.
    Vec3 first, advance;
    double first_t = 0;
    double inv_advance = 0;  // 1 / the largest of |advance|'s components: steps per voxel along the ray's fastest axis
    long long s = 0, count = 0;  // the next step; the steps that start before t1
    long long end = 0;           // the end of the run of steps in the current block (s < end: inside it)
    bool inside = false;         // the current block is interior (interior_block)
    // Where the next step starts, or infinity when none is left.
    double next_t() const { return s < count ? t0 + double(s) * step : std::numeric_limits<double>::infinity(); }
  };
  MarchCursor begin_march(const Vec3& io, const Vec3& id, double t0, double t1, double step) const {
    long long count = (long long)std::ceil((t1 - t0) / step);  // steps that start before t1
    while (count > 0 && !(t0 + double(count - 1) * step < t1)) --count;
    while (t0 + double(count) * step < t1) ++count;
    MarchCursor c;
    c.io = io, c.id = id, c.t0 = t0, c.t1 = t1, c.step = step, c.count = count;
    c.first_t = t0 + 0.5 * step;
    c.first = io + id * c.first_t, c.advance = id * step;
    c.inv_advance = 1 / std::max({std::fabs(c.advance.x), std::fabs(c.advance.y), std::fabs(c.advance.z)});
    return c;
  }
  // Takes the cursor's steps that start before t_limit, and at least the next
  // step or run of skipped steps, so that a caller alternating volumes moves on.
  // Always inlined: in its caller's frame the visit's sums and state stay in
  // registers, where through the closures' references GCC loaded and stored them
  // at every sample.
  template <typename KeepGoing, typename Visit>
  [[gnu::always_inline]] inline void march_until(MarchCursor& c, double t_limit, const KeepGoing& keep_going, const Visit& visit) const {
    // The cursor in locals (the visits cannot reach them), written back at the end.
    const Vec3 io = c.io, id = c.id;
    const double t0 = c.t0, t1 = c.t1, step = c.step;
    long long s = c.s, end = c.end;
    bool inside = c.inside;
    // The steps to take: those before `stop`, the first that starts at or after t_limit.
    long long stop = c.count;
    if (t_limit < std::numeric_limits<double>::infinity() && s < stop) {
      long long k = std::max((long long)std::ceil((t_limit - t0) / step), s + 1);
      while (k > s + 1 && !(t0 + double(k - 1) * step < t_limit)) --k;
      while (k < stop && t0 + double(k) * step < t_limit) ++k;
      stop = std::min(k, stop);
    }
    const Vec3 first = c.first, advance = c.advance;
    const double first_t = c.first_t;
    const long long last_step = c.count - 1;  // the one step t1 may cut short
    auto whole = [&](long long i, double& x, double& y, double& z) {  // whole step i's midpoint
      const double fi = double(i);
      x = first.x + advance.x * fi, y = first.y + advance.y * fi, z = first.z + advance.z * fi;
      return first_t + step * fi;
    };
    auto at = [&](long long i, double& dt, double& x, double& y, double& z) {
      if (i < last_step) {
        dt = step;
        return whole(i, x, y, z);
      }
      const double t = t0 + double(i) * step;
      dt = std::min(step, t1 - t);
      const double tm = t + 0.5 * dt;
      x = io.x + id.x * tm, y = io.y + id.y * tm, z = io.z + id.z * tm;
      return tm;
    };
    while (s < stop && keep_going()) {
      double dt, x, y, z;
      if (s >= end) {  // a new block: its run of steps, skipped when it shows nothing
        at(s, dt, x, y, z);
        const int fi = floor_int(x), fj = floor_int(y), fk = floor_int(z);
        assert(clear.empty() || clear.size() == shows.size());  // found for these flags
        const std::ptrdiff_t b = block_index(x, y, z, fi, fj, fk);
        if (const int d = b < 0 || clear.empty() ? 0 : clear[std::size_t(b)]; d >= 2) {
          // Every sample within 8 (d - 1) voxels (max norm) of this one lies in a
          // block that shows and is interior: one run takes them all, however many
          // blocks they cross (a voxel kept back for rounding). In a volume dense
          // with lines that is most of a ray, whose block tests cost 15 % of its march.
          // The samples are the block-by-block march's, but for steps longer than a
          // voxel: the sample a run ends on is then classed by its floor, not by the
          // exit of the block before, so one on a face, within rounding, may be left
          // out where its block shows nothing (it adds nothing) or be marked not inside.
          const double reach = double(block * (d - 1) - 1);
          end = s + 1 + (long long)std::min(reach * c.inv_advance, double(c.count - s - 1));  // (no overflow)
          inside = true;
        } else {
          const double exit = block_exit(io, id, fi, fj, fk);
          // The first step whose midpoint lies past this block.
          const long long past = exit < 1e300 ? ceil_int<long long>((exit - t0) / step - 0.5) : c.count;
          end = std::clamp(past, s + 1, c.count);
          if (!(b < 0 ? background_shows : shows[std::size_t(b)] != 0)) {
            s = end;
            continue;
          }
          inside = b >= 0 && interior_block(fi / block, fj / block, fk / block);
        }
      }
      const long long last = std::min(end, stop);
      for (const long long whole_end = std::min(last, last_step); s < whole_end && keep_going(); ++s) {
        const double tm = whole(s, x, y, z);
        visit(tm, step, x, y, z, inside);
      }
      if (s < last && keep_going()) {  // the ray's last step
        const double tm = at(s, dt, x, y, z);
        visit(tm, dt, x, y, z, inside);
        ++s;
      }
    }
    c.s = s, c.end = end, c.inside = inside;
  }
  // Where the ray io + t id (dense index space) leaves the block holding (x, y, z):
  // its t, or 1e300 for a ray that never does.
  double block_exit(const Vec3& io, const Vec3& id, double x, double y, double z) const {
    return block_exit(io, id, floor_int(x), floor_int(y), floor_int(z));
  }
  // The same from the floors of (x, y, z); a block's first voxel is the floor
  // rounded down to a multiple of 8, which clearing the low bits does (negative too).
  double block_exit(const Vec3& io, const Vec3& id, int fi, int fj, int fk) const {
    static_assert(block == 8, "a block's first voxel is its voxels' index with the low three bits clear");
    const double b[3] = {double(fi & ~7), double(fj & ~7), double(fk & ~7)};
    const double q[3] = {io.x, io.y, io.z}, v[3] = {id.x, id.y, id.z};
    double exit = 1e300;
    for (int a = 0; a < 3; ++a)
      if (v[a] != 0) exit = std::min(exit, ((v[a] > 0 ? b[a] + block : b[a]) - q[a]) / v[a]);
    return exit;
  }
};

}  // namespace flowscene

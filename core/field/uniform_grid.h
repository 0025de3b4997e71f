// A uniform grid of float vectors with trilinear interpolation.
//
// Nodes sit at origin + (i, j, k) * spacing for 0 <= i < nx (likewise j, k); node
// (i, j, k) is stored at index i + nx * (j + ny * k), x fastest, which is the order
// of seed 001's text format and of VTK's STRUCTURED_POINTS. The domain is the box
// spanned by the nodes; a point outside it samples as SampleStatus::outside.
#pragma once

#include "field/field.h"
#include "util/double_pair.h"
#include "util/large_page_allocator.h"

#if defined(__SSE2__)
#include <emmintrin.h>  // locate(): the x86-64 baseline
#endif

#include <algorithm>
#include <array>
#include <cstddef>
#include <vector>

namespace flowscene {

struct GridDims {
  int nx = 0, ny = 0, nz = 0;
  std::size_t count() const { return std::size_t(nx) * std::size_t(ny) * std::size_t(nz); }
};

class UniformGrid final : public Field {
 public:
  // dims: node counts (each >= 1); origin: world position of node (0,0,0);
  // spacing: node distance per axis in world units (each > 0).
  UniformGrid(GridDims dims, Point3 origin, Vec3 spacing);

  Sample sample(Point3 p) const override;
  Bounds3 bounds() const override;
  double cell_size(Point3 p) const override;
  Bounds3 cell_at(Point3 p, Vec3 dir) const override;
  GridKind kind() const override { return GridKind::uniform; }
  // Asks the cache for the nodes a sample at p reads, without waiting for them;
  // a point outside the domain asks for nothing.
  void prefetch(Point3 p) const;
  std::string describe() const override;

  GridDims dims() const { return dims_; }
  Point3 origin() const { return origin_; }
  Vec3 spacing() const { return spacing_; }
  Point3 node_position(int i, int j, int k) const {
    return {origin_.x + i * spacing_.x, origin_.y + j * spacing_.y, origin_.z + k * spacing_.z};
  }

  std::size_t index(int i, int j, int k) const {
    return std::size_t(i) + std::size_t(dims_.nx) * (std::size_t(j) + std::size_t(dims_.ny) * std::size_t(k));
  }
  // Stored vector at node (i, j, k), as floats.
  std::array<float, 3> node(int i, int j, int k) const {
    std::size_t n = 3 * index(i, j, k);
    return {data_[n], data_[n + 1], data_[n + 2]};
  }
  void set_node(int i, int j, int k, std::array<float, 3> v) {
    std::size_t n = 3 * index(i, j, k);
    data_[n] = v[0];
    data_[n + 1] = v[1];
    data_[n + 2] = v[2];
  }
  // Interleaved vx, vy, vz per node in storage order.
  using Storage = std::vector<float, LargePageAllocator<float>>;
  const Storage& data() const { return data_; }

 private:
  GridDims dims_;
  Point3 origin_;
  Vec3 spacing_;
  Vec3 inv_spacing_;
  // Per axis, for sample(): the largest grid coordinate (n - 1), the last cell's
  // index (n - 2, or 0 on a one-node axis) and the float stride to the next node
  // (0 on a one-node axis, which interpolates nothing).
  double max_coord_[3];
  int last_cell_[3];
  std::size_t stride_[3];
  Storage data_;

  // The first node of the cell holding p, and p's fractions f in it; nullptr
  // outside the domain (or for NaN).
  const float* locate(Point3 p, double f[3]) const;

  // Rare: some corner of the cell at c is NaN or Inf. Only nodes with nonzero
  // weight may count. Out of line, so that the common path keeps no corner values
  // live for it (they spilled to the stack and lengthened every sample).
  [[gnu::noinline, gnu::cold]] Sample sample_near_holes(const float* c, double fx, double fy, double fz) const;
};

namespace uniform_grid_detail {
// A node's x and y components as one SSE2 pair: the lerps below work on x and y at
// once and on z beside them, 2 operations per lerp instead of 3 per component.
using Pair = DoublePair;

struct Node3 {
  Pair xy;
  double z;
};

[[gnu::always_inline]] inline Node3 load(const float* c) { return {load_double_pair(c), double(c[2])}; }

template <bool exact_ends>
[[gnu::always_inline]] inline Node3 lerp(const Node3& u, const Node3& v, double t) {
  if constexpr (exact_ends) {
    if (t == 0.0) return u;
    if (t == 1.0) return v;
  }
  return {u.xy + t * (v.xy - u.xy), u.z + t * (v.z - u.z)};
}

// Trilinear interpolation from the cell's corner c, nested linear interpolation
// (seed 001, sec. 3). With `exact_ends`, a weight of exactly 0 or 1 takes one node
// only, so a NaN node with zero weight cannot poison a sample.
template <bool exact_ends>
[[gnu::always_inline]] inline Vec3 trilinear(const float* c, std::size_t sx, std::size_t sy, std::size_t sz, double fx,
                                             double fy, double fz) {
  const Node3 c00 = lerp<exact_ends>(load(c), load(c + sx), fx);
  const Node3 c10 = lerp<exact_ends>(load(c + sy), load(c + sy + sx), fx);
  const Node3 c01 = lerp<exact_ends>(load(c + sz), load(c + sz + sx), fx);
  const Node3 c11 = lerp<exact_ends>(load(c + sz + sy), load(c + sz + sy + sx), fx);
  const Node3 r = lerp<exact_ends>(lerp<exact_ends>(c00, c10, fy), lerp<exact_ends>(c01, c11, fy), fz);
  return {r.xy[0], r.xy[1], r.z};
}
}  // namespace uniform_grid_detail

// Defined here so that tracers that know the concrete type inline it.
[[gnu::always_inline]] inline const float* UniformGrid::locate(Point3 p, double f[3]) const {
#if defined(__SSE2__)
  // x and y as one pair of doubles (the same operations, so the same bits as the
  // scalar path): a sample strictly inside the nodes' box, nearly every one, takes
  // its cell as the truncated coordinates with no clamp. The far faces and
  // one-node axes take the scalar path.
  const __m128d u01 = _mm_mul_pd(_mm_sub_pd(_mm_set_pd(p.y, p.x), _mm_loadu_pd(&origin_.x)), _mm_loadu_pd(&inv_spacing_.x));
  const double u2 = (p.z - origin_.z) * inv_spacing_.z;
  const __m128d in01 = _mm_and_pd(_mm_cmpge_pd(u01, _mm_setzero_pd()), _mm_cmplt_pd(u01, _mm_loadu_pd(max_coord_)));
  if (_mm_movemask_pd(in01) == 3 && u2 >= 0.0 && u2 < max_coord_[2]) [[likely]] {
    const __m128i c01 = _mm_cvttpd_epi32(u01);
    const int c2 = int(u2);
    const __m128d f01 = _mm_sub_pd(u01, _mm_cvtepi32_pd(c01));
    f[0] = _mm_cvtsd_f64(f01), f[1] = _mm_cvtsd_f64(_mm_unpackhi_pd(f01, f01)), f[2] = u2 - c2;
    const int c0 = _mm_cvtsi128_si32(c01), c1 = _mm_cvtsi128_si32(_mm_shuffle_epi32(c01, 1));
    return &data_[3 * std::size_t(c0) + stride_[1] * std::size_t(c1) + stride_[2] * std::size_t(c2)];
  }
#endif
  const double u[3] = {(p.x - origin_.x) * inv_spacing_.x, (p.y - origin_.y) * inv_spacing_.y,
                       (p.z - origin_.z) * inv_spacing_.z};
  // One test for all three axes; NaN fails it too.
  if (!(u[0] >= 0.0 && u[1] >= 0.0 && u[2] >= 0.0 && u[0] <= max_coord_[0] && u[1] <= max_coord_[1] &&
        u[2] <= max_coord_[2]))
    return nullptr;
  int cell[3];
  for (int a = 0; a < 3; ++a) {
    cell[a] = std::min(int(u[a]), last_cell_[a]);
    f[a] = u[a] - cell[a];
  }
  return &data_[3 * std::size_t(cell[0]) + stride_[1] * std::size_t(cell[1]) + stride_[2] * std::size_t(cell[2])];
}

// Defined here so that tracers that know the concrete type inline it.
[[gnu::always_inline]] inline Sample UniformGrid::sample(Point3 p) const {
  using namespace uniform_grid_detail;
  double f[3];
  const float* c = locate(p, f);
  if (!c) return {{}, SampleStatus::outside};
  const Vec3 v = trilinear<false>(c, stride_[0], stride_[1], stride_[2], f[0], f[1], f[2]);
  if (is_finite(v)) [[likely]]
    return {v, SampleStatus::ok};
  return sample_near_holes(c, f[0], f[1], f[2]);
}

[[gnu::always_inline]] inline void UniformGrid::prefetch(Point3 p) const {
  double f[3];
  const float* c = locate(p, f);
  if (!c) return;
  // The cell's four rows of two nodes (24 bytes each way in x: one cache line, or two).
  for (const float* row : {c, c + stride_[1], c + stride_[2], c + stride_[1] + stride_[2]}) {
    __builtin_prefetch(row);
    __builtin_prefetch(row + 5);
  }
}

}  // namespace flowscene

// A uniform grid of float vectors with trilinear interpolation.
//
// Nodes sit at origin + (i, j, k) * spacing for 0 <= i < nx (likewise j, k); node
// (i, j, k) is stored at index i + nx * (j + ny * k), x fastest, which is the order
// of seed 001's text format and of VTK's STRUCTURED_POINTS. The domain is the box
// spanned by the nodes; a point outside it samples as SampleStatus::outside.
#pragma once

#include "field/field.h"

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
  const std::vector<float>& data() const { return data_; }

 private:
  GridDims dims_;
  Point3 origin_;
  Vec3 spacing_;
  Vec3 inv_spacing_;
  std::vector<float> data_;
};

namespace uniform_grid_detail {
// Cell index and fraction along one axis; a one-node axis has zero extent and
// interpolates nothing. Rejects NaN and points outside [0, n-1].
inline bool locate(double u, int n, int& i, double& f) {
  if (!(u >= 0.0) || u > double(n - 1)) return false;
  i = std::min(int(u), std::max(n - 2, 0));
  f = u - i;
  return true;
}

// Trilinear interpolation of component a from the cell's corner c, nested linear
// interpolation (seed 001, sec. 3). With `exact_ends`, a weight of exactly 0 or 1
// takes one node only, so a NaN node with zero weight cannot poison a sample.
template <bool exact_ends>
[[gnu::always_inline]] inline double trilinear(const float* c, std::size_t sx, std::size_t sy, std::size_t sz, int a, double fx, double fy,
                        double fz) {
  auto lerp = [](double u, double v, double t) {
    if constexpr (exact_ends) return t == 0.0 ? u : (t == 1.0 ? v : u + t * (v - u));
    return u + t * (v - u);
  };
  double c00 = lerp(c[a], c[sx + a], fx), c10 = lerp(c[sy + a], c[sy + sx + a], fx);
  double c01 = lerp(c[sz + a], c[sz + sx + a], fx), c11 = lerp(c[sz + sy + a], c[sz + sy + sx + a], fx);
  return lerp(lerp(c00, c10, fy), lerp(c01, c11, fy), fz);
}
}  // namespace uniform_grid_detail

// Defined here so that tracers that know the concrete type inline it.
[[gnu::always_inline]] inline Sample UniformGrid::sample(Point3 p) const {
  using namespace uniform_grid_detail;
  int i, j, k;
  double fx, fy, fz;
  if (!locate((p.x - origin_.x) * inv_spacing_.x, dims_.nx, i, fx) ||
      !locate((p.y - origin_.y) * inv_spacing_.y, dims_.ny, j, fy) ||
      !locate((p.z - origin_.z) * inv_spacing_.z, dims_.nz, k, fz))
    return {{}, SampleStatus::outside};
  const std::size_t sx = dims_.nx > 1 ? 3 : 0;
  const std::size_t sy = dims_.ny > 1 ? 3 * std::size_t(dims_.nx) : 0;
  const std::size_t sz = dims_.nz > 1 ? 3 * std::size_t(dims_.nx) * std::size_t(dims_.ny) : 0;
  const float* c = &data_[3 * index(i, j, k)];
  Vec3 v{trilinear<false>(c, sx, sy, sz, 0, fx, fy, fz), trilinear<false>(c, sx, sy, sz, 1, fx, fy, fz),
         trilinear<false>(c, sx, sy, sz, 2, fx, fy, fz)};
  if (is_finite(v)) return {v, SampleStatus::ok};
  // Rare: some corner is NaN or Inf. Only nodes with nonzero weight may count.
  v = {trilinear<true>(c, sx, sy, sz, 0, fx, fy, fz), trilinear<true>(c, sx, sy, sz, 1, fx, fy, fz),
       trilinear<true>(c, sx, sy, sz, 2, fx, fy, fz)};
  return {v, is_finite(v) ? SampleStatus::ok : SampleStatus::invalid};
}

}  // namespace flowscene

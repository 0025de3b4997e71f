// A uniform grid of float vectors with trilinear interpolation.
//
// Nodes sit at origin + (i, j, k) * spacing for 0 <= i < nx (likewise j, k); node
// (i, j, k) is stored at index i + nx * (j + ny * k), x fastest, which is the order
// of seed 001's text format and of VTK's STRUCTURED_POINTS. The domain is the box
// spanned by the nodes; a point outside it samples as SampleStatus::outside.
#pragma once

#include "field/field.h"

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
  std::vector<float> data_;
};

}  // namespace flowscene

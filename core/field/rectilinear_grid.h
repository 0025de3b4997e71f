// A rectilinear grid: per-axis node coordinates (strictly increasing, any spacing,
// e.g. a boundary layer stretched over six decades), vectors stored as float or
// double, trilinear interpolation.
//
// Node (i, j, k) sits at (x[i], y[j], z[k]) and is stored at i + nx * (j + ny * k),
// x fastest (VTK's RECTILINEAR_GRID order). Locating a point is a binary search per
// axis, O(1) on axes whose spacing is uniform.
#pragma once

#include "field/field.h"

#include <cstddef>
#include <vector>

namespace flowscene {

template <typename Real>
class RectilinearGridT final : public Field {
 public:
  // Throws UsageError unless each axis has >= 1 strictly increasing finite coordinate.
  RectilinearGridT(std::vector<double> x, std::vector<double> y, std::vector<double> z);

  Sample sample(Point3 p) const override;
  Bounds3 bounds() const override;
  // The smallest spacing of the cell containing p (the whole grid's when p is outside).
  double cell_size(Point3 p) const override;
  Bounds3 cell_at(Point3 p, Vec3 dir) const override;
  GridKind kind() const override { return GridKind::rectilinear; }
  std::string describe() const override;

  int nx() const { return int(coords_[0].size()); }
  int ny() const { return int(coords_[1].size()); }
  int nz() const { return int(coords_[2].size()); }
  const std::vector<double>& coords(int axis) const { return coords_[axis]; }
  std::size_t index(int i, int j, int k) const {
    return std::size_t(i) + std::size_t(nx()) * (std::size_t(j) + std::size_t(ny()) * std::size_t(k));
  }
  void set_node(int i, int j, int k, Vec3 v);
  Vec3 node(int i, int j, int k) const;
  std::vector<Real>& data() { return data_; }  // interleaved xyz, storage order
  const std::vector<Real>& data() const { return data_; }

 private:
  // Cell index and fraction on one axis; false outside.
  bool locate(int axis, double u, int& i, double& f) const;

  std::vector<double> coords_[3];
  bool uniform_[3] = {false, false, false};
  double min_spacing_ = 0;
  std::vector<Real> data_;
};

using RectilinearGrid = RectilinearGridT<float>;
using RectilinearGridD = RectilinearGridT<double>;

}  // namespace flowscene

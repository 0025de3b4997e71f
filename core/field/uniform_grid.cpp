#include "field/uniform_grid.h"

#include "util/errors.h"

#include <algorithm>
#include <cmath>
#include <sstream>

namespace flowscene {

UniformGrid::UniformGrid(GridDims dims, Point3 origin, Vec3 spacing)
    : dims_(dims), origin_(origin), spacing_(spacing), inv_spacing_{1 / spacing.x, 1 / spacing.y, 1 / spacing.z} {
  if (dims.nx < 1 || dims.ny < 1 || dims.nz < 1)
    throw UsageError("grid dimensions must be at least 1 per axis");
  if (!(spacing.x > 0 && spacing.y > 0 && spacing.z > 0))
    throw UsageError("grid spacing must be positive on every axis");
  const int n[3] = {dims.nx, dims.ny, dims.nz};
  std::size_t stride = 3;
  for (int a = 0; a < 3; ++a) {
    max_coord_[a] = double(n[a] - 1);
    last_cell_[a] = std::max(n[a] - 2, 0);
    stride_[a] = n[a] > 1 ? stride : 0;
    stride *= std::size_t(n[a]);
  }
  data_.assign(3 * dims.count(), 0.0f);
}

Sample UniformGrid::sample_near_holes(const float* c, double fx, double fy, double fz) const {
  const Vec3 v = uniform_grid_detail::trilinear<true>(c, stride_[0], stride_[1], stride_[2], fx, fy, fz);
  return {v, is_finite(v) ? SampleStatus::ok : SampleStatus::invalid};
}

Bounds3 UniformGrid::bounds() const {
  return {origin_, node_position(dims_.nx - 1, dims_.ny - 1, dims_.nz - 1)};
}

double UniformGrid::cell_size(Point3) const {
  return std::min({spacing_.x, spacing_.y, spacing_.z});
}

Bounds3 UniformGrid::cell_at(Point3 p, Vec3 dir) const {
  const int n[3] = {dims_.nx, dims_.ny, dims_.nz};
  double lo[3], hi[3];
  for (int a = 0; a < 3; ++a) {
    const double h = spacing_[a], o = origin_[a];
    if (n[a] == 1) {  // a one-node axis: the cell is the plane itself
      lo[a] = hi[a] = o;
      continue;
    }
    double t = (p[a] - o) / h;
    double i = std::floor(t);
    if (t == i && dir[a] < 0) i -= 1;
    i = std::clamp(i, 0.0, double(n[a] - 2));
    lo[a] = o + i * h;
    hi[a] = o + (i + 1) * h;
  }
  return {{lo[0], lo[1], lo[2]}, {hi[0], hi[1], hi[2]}};
}

std::string UniformGrid::describe() const {
  std::ostringstream s;
  Bounds3 b = bounds();
  s << "uniform " << dims_.nx << "x" << dims_.ny << "x" << dims_.nz << " over [" << b.min.x << ","
    << b.max.x << "]x[" << b.min.y << "," << b.max.y << "]x[" << b.min.z << "," << b.max.z << "]";
  return s.str();
}

}  // namespace flowscene

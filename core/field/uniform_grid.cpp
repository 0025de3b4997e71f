#include "field/uniform_grid.h"

#include "util/errors.h"

#include <algorithm>
#include <cmath>
#include <sstream>

namespace flowscene {

UniformGrid::UniformGrid(GridDims dims, Point3 origin, Vec3 spacing)
    : dims_(dims), origin_(origin), spacing_(spacing) {
  if (dims.nx < 1 || dims.ny < 1 || dims.nz < 1)
    throw UsageError("grid dimensions must be at least 1 per axis");
  if (!(spacing.x > 0 && spacing.y > 0 && spacing.z > 0))
    throw UsageError("grid spacing must be positive on every axis");
  data_.assign(3 * dims.count(), 0.0f);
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

namespace {
// Cell index and fraction along one axis; a one-node axis has zero extent and
// interpolates nothing.
inline bool locate(double u, int n, int& i, double& f) {
  if (!(u >= 0.0) || u > double(n - 1)) return false;  // also rejects NaN
  if (n == 1) {
    i = 0;
    f = 0.0;
    return true;
  }
  i = std::min(int(u), n - 2);
  f = u - i;
  return true;
}
}  // namespace

Sample UniformGrid::sample(Point3 p) const {
  int i, j, k;
  double fx, fy, fz;
  if (!locate((p.x - origin_.x) / spacing_.x, dims_.nx, i, fx) ||
      !locate((p.y - origin_.y) / spacing_.y, dims_.ny, j, fy) ||
      !locate((p.z - origin_.z) / spacing_.z, dims_.nz, k, fz))
    return {{}, SampleStatus::outside};

  const int di = dims_.nx > 1 ? 1 : 0;
  const int dj = dims_.ny > 1 ? 1 : 0;
  const int dk = dims_.nz > 1 ? 1 : 0;
  double out[3] = {0, 0, 0};
  // Trilinear: weights are products of per-axis linear weights (seed 001, sec. 3).
  for (int c = 0; c < 8; ++c) {
    int oi = c & 1, oj = (c >> 1) & 1, ok = (c >> 2) & 1;
    double w = (oi ? fx : 1 - fx) * (oj ? fy : 1 - fy) * (ok ? fz : 1 - fz);
    if (w == 0.0) continue;
    const float* v = &data_[3 * index(i + oi * di, j + oj * dj, k + ok * dk)];
    out[0] += w * v[0];
    out[1] += w * v[1];
    out[2] += w * v[2];
  }
  Vec3 v{out[0], out[1], out[2]};
  return {v, is_finite(v) ? SampleStatus::ok : SampleStatus::invalid};
}

}  // namespace flowscene

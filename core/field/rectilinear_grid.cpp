#include "field/rectilinear_grid.h"

#include "util/errors.h"

#include <algorithm>
#include <cmath>
#include <sstream>

namespace flowscene {

template <typename Real>
RectilinearGridT<Real>::RectilinearGridT(std::vector<double> x, std::vector<double> y, std::vector<double> z)
    : coords_{std::move(x), std::move(y), std::move(z)} {
  min_spacing_ = 1e300;
  const char* names = "xyz";
  for (int a = 0; a < 3; ++a) {
    const auto& c = coords_[a];
    if (c.empty()) throw UsageError(std::string("rectilinear grid: no ") + names[a] + " coordinates");
    for (double v : c)
      if (!std::isfinite(v)) throw UsageError(std::string("rectilinear grid: non-finite ") + names[a] + " coordinate");
    for (std::size_t i = 1; i < c.size(); ++i) {
      if (!(c[i] > c[i - 1]))
        throw UsageError(std::string("rectilinear grid: ") + names[a] + " coordinates must increase strictly (index " +
                         std::to_string(i) + ")");
      min_spacing_ = std::min(min_spacing_, c[i] - c[i - 1]);
    }
    // Uniform within 1e-9 of the mean spacing: locate by division instead of search.
    if (c.size() > 1) {
      double h = (c.back() - c.front()) / double(c.size() - 1);
      uniform_[a] = true;
      for (std::size_t i = 1; i < c.size() && uniform_[a]; ++i)
        uniform_[a] = std::fabs((c[i] - c[i - 1]) - h) <= 1e-9 * h;
    }
  }
  if (min_spacing_ == 1e300) min_spacing_ = 1.0;
  const double count = double(coords_[0].size()) * double(coords_[1].size()) * double(coords_[2].size());
  if (count * 3 * sizeof(Real) > 64e9) throw UsageError("rectilinear grid: more than 64 GB of nodes");
  data_.assign(3 * std::size_t(count), Real(0));
}

template <typename Real>
Bounds3 RectilinearGridT<Real>::bounds() const {
  return {{coords_[0].front(), coords_[1].front(), coords_[2].front()},
          {coords_[0].back(), coords_[1].back(), coords_[2].back()}};
}

template <typename Real>
bool RectilinearGridT<Real>::locate(int axis, double u, int& i, double& f) const {
  const auto& c = coords_[axis];
  if (!(u >= c.front() && u <= c.back())) return false;  // also rejects NaN
  const int n = int(c.size());
  if (n == 1) {
    i = 0;
    f = 0;
    return true;
  }
  if (uniform_[axis]) {
    double t = (u - c.front()) / (c.back() - c.front()) * (n - 1);
    i = std::clamp(int(t), 0, n - 2);
  } else {
    i = int(std::upper_bound(c.begin(), c.end(), u) - c.begin()) - 1;
    i = std::clamp(i, 0, n - 2);
  }
  f = std::clamp((u - c[i]) / (c[i + 1] - c[i]), 0.0, 1.0);
  return true;
}

template <typename Real>
Sample RectilinearGridT<Real>::sample(Point3 p) const {
  int ii[3];
  double ff[3];
  for (int a = 0; a < 3; ++a)
    if (!locate(a, p[a], ii[a], ff[a])) return {{}, SampleStatus::outside};
  const int di = nx() > 1, dj = ny() > 1, dk = nz() > 1;
  double out[3] = {0, 0, 0};
  for (int c = 0; c < 8; ++c) {
    int oi = c & 1, oj = (c >> 1) & 1, ok = (c >> 2) & 1;
    double w = (oi ? ff[0] : 1 - ff[0]) * (oj ? ff[1] : 1 - ff[1]) * (ok ? ff[2] : 1 - ff[2]);
    if (w == 0.0) continue;
    const Real* v = &data_[3 * index(ii[0] + oi * di, ii[1] + oj * dj, ii[2] + ok * dk)];
    out[0] += w * double(v[0]);
    out[1] += w * double(v[1]);
    out[2] += w * double(v[2]);
  }
  Vec3 v{out[0], out[1], out[2]};
  return {v, is_finite(v) ? SampleStatus::ok : SampleStatus::invalid};
}

template <typename Real>
double RectilinearGridT<Real>::cell_size(Point3 p) const {
  double h = 1e300;
  for (int a = 0; a < 3; ++a) {
    int i;
    double f;
    if (coords_[a].size() < 2) continue;
    if (!locate(a, p[a], i, f)) return min_spacing_;
    h = std::min(h, coords_[a][i + 1] - coords_[a][i]);
  }
  return h == 1e300 ? min_spacing_ : h;
}

template <typename Real>
Bounds3 RectilinearGridT<Real>::cell_at(Point3 p, Vec3 dir) const {
  double lo[3], hi[3];
  for (int a = 0; a < 3; ++a) {
    const auto& c = coords_[a];
    const int n = int(c.size());
    if (n == 1) {
      lo[a] = hi[a] = c[0];
      continue;
    }
    int i = int(std::upper_bound(c.begin(), c.end(), p[a]) - c.begin()) - 1;
    if (i >= 0 && i < n && c[i] == p[a] && dir[a] < 0) i -= 1;  // on a face, moving down
    i = std::clamp(i, 0, n - 2);
    lo[a] = c[i];
    hi[a] = c[i + 1];
  }
  return {{lo[0], lo[1], lo[2]}, {hi[0], hi[1], hi[2]}};
}

template <typename Real>
void RectilinearGridT<Real>::set_node(int i, int j, int k, Vec3 v) {
  std::size_t n = 3 * index(i, j, k);
  data_[n] = Real(v.x);
  data_[n + 1] = Real(v.y);
  data_[n + 2] = Real(v.z);
}

template <typename Real>
Vec3 RectilinearGridT<Real>::node(int i, int j, int k) const {
  std::size_t n = 3 * index(i, j, k);
  return {double(data_[n]), double(data_[n + 1]), double(data_[n + 2])};
}

template <typename Real>
std::string RectilinearGridT<Real>::describe() const {
  std::ostringstream s;
  Bounds3 b = bounds();
  s << "rectilinear " << nx() << "x" << ny() << "x" << nz() << " (" << (sizeof(Real) == 4 ? "float" : "double")
    << ") over [" << b.min.x << "," << b.max.x << "]x[" << b.min.y << "," << b.max.y << "]x[" << b.min.z << ","
    << b.max.z << "], smallest spacing " << min_spacing_;
  return s.str();
}

template class RectilinearGridT<float>;
template class RectilinearGridT<double>;

}  // namespace flowscene

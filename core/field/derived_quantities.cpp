#include "field/derived_quantities.h"

#include "util/errors.h"

#include <algorithm>
#include <array>
#include <cmath>
#include <numbers>

namespace flowscene {

namespace {
using Matrix = std::array<std::array<double, 3>, 3>;

struct QuantityName {
  Quantity q;
  const char* name;
};
constexpr QuantityName names[] = {
    {Quantity::speed, "speed"},
    {Quantity::vorticity_magnitude, "vorticity_magnitude"},
    {Quantity::helicity, "helicity"},
    {Quantity::divergence, "divergence"},
    {Quantity::q_criterion, "q_criterion"},
    {Quantity::lambda2, "lambda2"},
    {Quantity::perturbation_speed, "perturbation_speed"},
    {Quantity::density, "density"},
    {Quantity::pressure, "pressure"},
    {Quantity::mach_number, "mach_number"},
};

bool is_field_scalar(Quantity q) {
  return q == Quantity::density || q == Quantity::pressure || q == Quantity::mach_number;
}

// Eigenvalues of a symmetric 3x3 matrix in ascending order, by the trigonometric
// solution of the characteristic cubic (Smith 1961).
std::array<double, 3> symmetric_eigenvalues(const Matrix& a) {
  const double p1 = a[0][1] * a[0][1] + a[0][2] * a[0][2] + a[1][2] * a[1][2];
  const double q = (a[0][0] + a[1][1] + a[2][2]) / 3.0;
  if (p1 <= 1e-30 * (q * q + 1e-300)) {  // diagonal
    std::array<double, 3> e{a[0][0], a[1][1], a[2][2]};
    std::sort(e.begin(), e.end());
    return e;
  }
  const double p2 = (a[0][0] - q) * (a[0][0] - q) + (a[1][1] - q) * (a[1][1] - q) + (a[2][2] - q) * (a[2][2] - q) + 2 * p1;
  const double p = std::sqrt(p2 / 6.0);
  Matrix b;
  for (int i = 0; i < 3; ++i)
    for (int j = 0; j < 3; ++j) b[i][j] = (a[i][j] - (i == j ? q : 0.0)) / p;
  const double det = b[0][0] * (b[1][1] * b[2][2] - b[1][2] * b[2][1]) - b[0][1] * (b[1][0] * b[2][2] - b[1][2] * b[2][0]) +
                     b[0][2] * (b[1][0] * b[2][1] - b[1][1] * b[2][0]);
  const double r = std::clamp(det / 2.0, -1.0, 1.0);
  const double phi = std::acos(r) / 3.0;
  const double e3 = q + 2 * p * std::cos(phi);
  const double e1 = q + 2 * p * std::cos(phi + 2.0 * std::numbers::pi / 3.0);
  const double e2 = 3 * q - e1 - e3;
  std::array<double, 3> e{e1, e2, e3};
  std::sort(e.begin(), e.end());
  return e;
}
}  // namespace

const char* to_string(Quantity q) {
  for (const auto& n : names)
    if (n.q == q) return n.name;
  return "unknown";
}

Quantity parse_quantity(const std::string& text) {
  std::string known;
  for (const auto& n : names) {
    if (text == n.name) return n.q;
    known += (known.empty() ? "" : ", ") + std::string(n.name);
  }
  throw UsageError("unknown quantity '" + text + "' (known: " + known + ")");
}

bool needs_gradient(Quantity q) {
  return q != Quantity::speed && q != Quantity::perturbation_speed && !is_field_scalar(q);
}

int field_scalar_index(const Field& field, Quantity q) {
  if (!is_field_scalar(q)) return -1;
  const auto& names = field.scalar_names();
  for (std::size_t n = 0; n < names.size(); ++n)
    if (names[n] == to_string(q)) return int(n);
  return -1;
}

void require_quantity(const Field& field, Quantity q) {
  if (is_field_scalar(q) && field_scalar_index(field, q) < 0)
    throw UsageError(std::string("quantity '") + to_string(q) + "' needs a field that carries it (a PLOT3D grid with its "
                     "solution, ?q=FILE); " + field.describe() + " has only vectors");
}

std::optional<Matrix> velocity_gradient(const Field& field, Point3 p) {
  const double h = field.cell_size(p);
  Matrix J{};
  const Vec3 unit[3] = {{1, 0, 0}, {0, 1, 0}, {0, 0, 1}};
  const Sample centre = field.sample(p);
  for (int a = 0; a < 3; ++a) {
    const Sample plus = field.sample(p + unit[a] * h), minus = field.sample(p - unit[a] * h);
    const bool up = plus.status == SampleStatus::ok, down = minus.status == SampleStatus::ok;
    Vec3 d;
    if (up && down) d = (plus.v - minus.v) / (2 * h);
    else if (up && centre.status == SampleStatus::ok) d = (plus.v - centre.v) / h;
    else if (down && centre.status == SampleStatus::ok) d = (centre.v - minus.v) / h;
    else if (centre.status == SampleStatus::ok && field.bounds().extent()[a] == 0) d = {};  // a flat axis
    else return std::nullopt;
    for (int i = 0; i < 3; ++i) J[i][a] = d[i];
  }
  return J;
}

Vec3 vorticity(const Matrix& J) {
  return {J[2][1] - J[1][2], J[0][2] - J[2][0], J[1][0] - J[0][1]};
}

double q_criterion(const Matrix& J) {
  double s2 = 0, o2 = 0;
  for (int i = 0; i < 3; ++i)
    for (int j = 0; j < 3; ++j) {
      const double s = 0.5 * (J[i][j] + J[j][i]), o = 0.5 * (J[i][j] - J[j][i]);
      s2 += s * s, o2 += o * o;
    }
  return 0.5 * (o2 - s2);
}

double lambda2(const Matrix& J) {
  Matrix S, O, M{};
  for (int i = 0; i < 3; ++i)
    for (int j = 0; j < 3; ++j) S[i][j] = 0.5 * (J[i][j] + J[j][i]), O[i][j] = 0.5 * (J[i][j] - J[j][i]);
  for (int i = 0; i < 3; ++i)
    for (int j = 0; j < 3; ++j)
      for (int k = 0; k < 3; ++k) M[i][j] += S[i][k] * S[k][j] + O[i][k] * O[k][j];
  return symmetric_eigenvalues(M)[1];
}

Vec3 estimate_free_stream(const Field& field, int n) {
  if (const auto stated = field.free_stream()) return *stated;
  const Bounds3 b = field.bounds();
  Vec3 sum;
  long long count = 0;
  for (int axis = 0; axis < 3; ++axis)
    for (int side = 0; side < 2; ++side)
      for (int j = 0; j < n; ++j)
        for (int i = 0; i < n; ++i) {
          const int u = (axis + 1) % 3, w = (axis + 2) % 3;
          double c[3];
          c[axis] = side ? b.max[axis] : b.min[axis];
          c[u] = b.min[u] + (i + 0.5) / n * (b.max[u] - b.min[u]);
          c[w] = b.min[w] + (j + 0.5) / n * (b.max[w] - b.min[w]);
          const Sample s = field.sample({c[0], c[1], c[2]});
          if (s.status == SampleStatus::ok) sum += s.v, ++count;
        }
  return count ? sum / double(count) : Vec3{};
}

std::optional<double> evaluate_quantity(const Field& field, Quantity q, Point3 p, const Vec3& free_stream) {
  if (is_field_scalar(q)) return field.sample_scalar(field_scalar_index(field, q), p);
  const Sample s = field.sample(p);
  if (s.status != SampleStatus::ok) return std::nullopt;
  switch (q) {
    case Quantity::speed: return length(s.v);
    case Quantity::perturbation_speed: return length(s.v - free_stream);
    default: break;
  }
  const auto J = velocity_gradient(field, p);
  if (!J) return std::nullopt;
  double value = 0;
  switch (q) {
    case Quantity::vorticity_magnitude: value = length(vorticity(*J)); break;
    case Quantity::helicity: value = dot(s.v, vorticity(*J)); break;
    case Quantity::divergence: value = (*J)[0][0] + (*J)[1][1] + (*J)[2][2]; break;
    case Quantity::q_criterion: value = q_criterion(*J); break;
    case Quantity::lambda2: value = lambda2(*J); break;
    default: break;
  }
  if (!std::isfinite(value)) return std::nullopt;
  return value;
}

}  // namespace flowscene

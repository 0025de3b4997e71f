#include "trace/accuracy.h"

#include "field/analytic_field.h"
#include "field/builtin_fields.h"
#include "field/rectilinear_grid.h"
#include "trace/seeding.h"
#include "trace/streamlines.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <functional>
#include <memory>
#include <numbers>

namespace flowscene {

namespace {

// A linear field on a double-precision grid: trilinear interpolation reproduces it
// exactly, so the only error left is the integrator's.
std::unique_ptr<RectilinearGridD> linear_grid(const std::function<Vec3(Point3)>& f, int n) {
  std::vector<double> c(n);
  for (int i = 0; i < n; ++i) c[i] = double(i) / (n - 1);
  auto g = std::make_unique<RectilinearGridD>(c, c, c);
  for (int k = 0; k < n; ++k)
    for (int j = 0; j < n; ++j)
      for (int i = 0; i < n; ++i) g->set_node(i, j, k, f({c[i], c[j], c[k]}));
  return g;
}

struct Case {
  std::string name;
  std::unique_ptr<Field> field;
  std::vector<Point3> seeds;
  double length = 1;  // arc length traced per curve, world units
  // The exact point at arc length s from seed c, when known.
  std::function<Point3(std::size_t c, double s)> exact;
};

constexpr double helix_pitch = 0.1;  // v_z of the helix

Case rotation_case(int seeds) {
  Case c;
  c.name = "rotation";
  c.field = linear_grid([](Point3 p) { return Vec3{-(p.y - 0.5), p.x - 0.5, 0.0}; }, 17);
  auto u = seed_random_box({{0.1, 0, 0.2}, {0.4, 2 * std::numbers::pi, 0.8}}, seeds, 11);  // (R, angle, z)
  for (const Point3& q : u) c.seeds.push_back({0.5 + q.x * std::cos(q.y), 0.5 + q.x * std::sin(q.y), q.z});
  c.exact = [u](std::size_t k, double s) {
    double a = u[k].y + s / u[k].x;
    return Point3{0.5 + u[k].x * std::cos(a), 0.5 + u[k].x * std::sin(a), u[k].z};
  };
  c.length = 1.0;
  return c;
}

Case helix_case(int seeds) {
  Case c;
  c.name = "helix";
  c.field = linear_grid([](Point3 p) { return Vec3{-(p.y - 0.5), p.x - 0.5, helix_pitch}; }, 17);
  auto u = seed_random_box({{0.1, 0, 0.05}, {0.4, 2 * std::numbers::pi, 0.3}}, seeds, 12);
  for (const Point3& q : u) c.seeds.push_back({0.5 + q.x * std::cos(q.y), 0.5 + q.x * std::sin(q.y), q.z});
  c.exact = [u](std::size_t k, double s) {
    const double w = std::hypot(u[k].x, helix_pitch);  // speed along the helix
    double a = u[k].y + s / w;
    return Point3{0.5 + u[k].x * std::cos(a), 0.5 + u[k].x * std::sin(a), u[k].z + helix_pitch * s / w};
  };
  c.length = 1.0;
  return c;
}

Case builtin_case(const std::string& name, int res, Bounds3 seed_box, double length, int seeds) {
  Case c;
  c.name = name;
  c.field = std::make_unique<UniformGrid>(make_builtin_field(name, {{"res", std::to_string(res)}}));
  c.seeds = seed_random_box(seed_box, seeds, 13);
  c.length = length;
  return c;
}

// ABC flow evaluated from its formula (no grid): smooth everywhere, so the
// integrators' orders show undisturbed. The streamline-engine issue's
// work-precision target (dopri5 against RK4 at equal error) is stated on it.
Case abc_analytic_case(Bounds3 seed_box, double length, int seeds) {
  Case c;
  c.name = "abc (analytic)";
  const double two_pi = 2.0 * std::numbers::pi;
  c.field = std::make_unique<AnalyticField>(abc_velocity, Bounds3{{0, 0, 0}, {two_pi, two_pi, two_pi}}, two_pi / 47,
                                            "abc");
  c.seeds = seed_random_box(seed_box, seeds, 13);
  c.length = length;
  return c;
}

// Distance from each traced point to the answer at the same arc length.
struct ErrorStats {
  double max = 0, mean = 0;
};

ErrorStats errors_against_exact(const CurveSet& traced, const Case& c) {
  ErrorStats e;
  std::size_t n = 0;
  for (std::size_t k = 0; k < traced.curves(); ++k)
    for (std::size_t i = traced.begin(k); i < traced.end(k); ++i) {
      double d = distance(traced.positions[i], c.exact(k, traced.arc_length[i]));
      e.max = std::max(e.max, d);
      e.mean += d;
      ++n;
    }
  if (n) e.mean /= double(n);
  return e;
}

struct Setting {
  Integrator integrator;
  std::string label;
  double value;  // h in cells, or rtol
  bool face_stops = true;
};

std::vector<Setting> settings() {
  std::vector<Setting> s;
  char label[64];
  for (double h : {1.0, 0.5, 0.25, 0.125, 0.0625}) {
    std::snprintf(label, sizeof label, "h=%g cells", h);
    s.push_back({Integrator::euler, label, h});
  }
  for (double h : {2.0, 1.0, 0.5, 0.25, 0.125, 0.0625}) {
    std::snprintf(label, sizeof label, "h=%g cells", h);
    s.push_back({Integrator::rk4, label, h});
  }
  for (bool stops : {true, false})
    for (double r : {1e-3, 1e-4, 1e-5, 1e-6, 1e-7, 1e-8, 1e-9, 1e-10}) {
      std::snprintf(label, sizeof label, "rtol=%g", r);
      s.push_back({Integrator::dopri5, label, r, stops});
    }
  s.push_back({Integrator::cellface, "faces", 0});
  return s;
}

}  // namespace

std::vector<AccuracyRow> run_trace_accuracy(const AccuracyOptions& options, const ProgressCallback& progress) {
  std::vector<Case> cases;
  cases.push_back(rotation_case(options.seeds));
  cases.push_back(helix_case(options.seeds));
  cases.push_back(builtin_case("abc", 48, {{1, 1, 1}, {5, 5, 5}}, 3.0, options.seeds));
  cases.push_back(abc_analytic_case({{1, 1, 1}, {5, 5, 5}}, 3.0, options.seeds));
  cases.push_back(builtin_case("tornado", 64, {{0.3, 0.3, 0.1}, {0.7, 0.7, 0.6}}, 1.0, options.seeds));

  const auto all = settings();
  std::vector<AccuracyRow> rows;
  std::size_t done = 0;
  for (const Case& c : cases) {
    const double cell = c.field->cell_size(c.field->bounds().center());
    TraceParams base;
    base.max_length = c.length;
    base.max_steps = 10'000'000;
    base.detect_loops = false;  // measure the integrator over the full length

    CurveSet reference;
    if (!c.exact) {
      TraceParams ref = base;
      ref.integrator = Integrator::dopri5;
      ref.step = 0;
      ref.rtol = 1e-12;
      ref.atol = 1e-14;
      ref.output_spacing = 0.01 * cell;  // dense enough that interpolating it adds < 1e-9
      reference = trace_streamlines(*c.field, c.seeds, ref);
    }

    for (const Setting& s : all) {
      // A formula has no cells: with or without face stops is the same run.
      if (!s.face_stops && c.field->kind() == GridKind::analytic) {
        ++done;
        continue;
      }
      TraceParams p = base;
      p.integrator = s.integrator;
      p.stop_at_cell_faces = s.face_stops;
      if (s.integrator == Integrator::dopri5) {
        p.step = 0;
        p.rtol = s.value;
        p.atol = s.value * 1e-3;
      } else {
        p.step = s.value * cell;
      }
      AccuracyRow row;
      row.field = c.name;
      row.integrator = std::string(to_string(s.integrator)) + (s.face_stops ? "" : " (no face stops)");
      row.setting = s.label;
      row.setting_value = s.value;
      row.seconds = 1e300;
      CurveSet traced;
      for (int r = 0; r < std::max(1, options.repeats); ++r) {
        TraceStats stats;
        auto t0 = std::chrono::steady_clock::now();
        traced = trace_streamlines(*c.field, c.seeds, p, &stats);
        row.seconds = std::min(row.seconds, std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count());
        row.evaluations = stats.evaluations;
        row.steps = stats.steps;
      }
      if (c.exact) {
        ErrorStats e = errors_against_exact(traced, c);
        row.max_error = e.max;
        row.mean_error = e.mean;
      } else {
        CurveErrors e = compare_at_equal_arc_length(traced, reference);
        row.max_error = e.max;
        row.mean_error = e.mean;
      }
      rows.push_back(row);
      if (progress) progress("accuracy", double(++done) / double(all.size() * cases.size()));
    }
  }
  return rows;
}

namespace {

// dx/ds at reference point j of curve [begin, end): the derivative of the parabola
// through j and its two neighbours (one-sided at the ends), in arc length.
Vec3 reference_tangent(const CurveSet& ref, std::size_t begin, std::size_t end, std::size_t j) {
  if (end - begin < 3) return end - begin == 2 ? ref.positions[begin + 1] - ref.positions[begin] : Vec3{};
  const std::size_t m = std::clamp(j, begin + 1, end - 2);  // middle of the three points
  const double s0 = ref.arc_length[m - 1], s1 = ref.arc_length[m], s2 = ref.arc_length[m + 1], t = ref.arc_length[j];
  const double d01 = s0 - s1, d02 = s0 - s2, d12 = s1 - s2;
  // Points (nearly) on top of each other make the parabola ill-conditioned: take
  // the chord over the pair instead.
  if (std::fabs(d01) < 1e-6 * std::fabs(d12) || std::fabs(d12) < 1e-6 * std::fabs(d01)) {
    const double span = s2 - s0;
    return span != 0 ? (ref.positions[m + 1] - ref.positions[m - 1]) / span : Vec3{};
  }
  // Derivatives of the Lagrange basis polynomials at t.
  const double l0 = ((t - s1) + (t - s2)) / (d01 * d02);
  const double l2 = ((t - s0) + (t - s1)) / (d02 * d12);
  // The three derivatives sum to zero, so the middle point drops out of differences.
  return (ref.positions[m - 1] - ref.positions[m]) * l0 + (ref.positions[m + 1] - ref.positions[m]) * l2;
}

// The reference at arc length s on its segment [j, j+1]: cubic Hermite.
Point3 reference_at(const CurveSet& ref, std::size_t begin, std::size_t end, std::size_t j, double s) {
  const double span = ref.arc_length[j + 1] - ref.arc_length[j];
  const Point3 &a = ref.positions[j], &b = ref.positions[j + 1];
  if (!(span > 0)) return a;
  const double u = (s - ref.arc_length[j]) / span, u2 = u * u, u3 = u2 * u;
  const Vec3 ta = reference_tangent(ref, begin, end, j) * span, tb = reference_tangent(ref, begin, end, j + 1) * span;
  return a + (b - a) * (3 * u2 - 2 * u3) + ta * (u3 - 2 * u2 + u) + tb * (u3 - u2);
}

}  // namespace

CurveErrors compare_at_equal_arc_length(const CurveSet& traced, const CurveSet& ref) {
  CurveErrors e;
  e.per_curve_max.assign(traced.curves(), 0.0);
  std::size_t n = 0;
  // A curve that leaves the domain ends on a straight segment clipped at the
  // boundary: first order by design and at most one step long, so it measures the
  // boundary rule, not the integrator. Those end segments are left out on both sides.
  auto left = [](const CurveSet& c, std::size_t k, bool at_end) {
    const auto& t = at_end ? c.termination : c.termination_start;
    return k < t.size() && t[k] == Termination::left_domain;
  };
  for (std::size_t k = 0; k < traced.curves() && k < ref.curves(); ++k) {
    std::size_t begin = ref.begin(k), end = ref.end(k);
    if (left(ref, k, false) && end - begin > 2) ++begin;
    if (left(ref, k, true) && end - begin > 2) --end;
    std::size_t first = traced.begin(k), last = traced.end(k);
    if (left(traced, k, false) && last > first) ++first;
    if (left(traced, k, true) && last > first) --last;
    std::size_t j = begin;
    for (std::size_t i = first; i < last; ++i) {
      const double s = traced.arc_length[i];
      while (j + 1 < end && ref.arc_length[j + 1] < s) ++j;
      if (j + 1 >= end || ref.arc_length[j] > s) continue;  // beyond the reference's reach
      const double d = distance(traced.positions[i], reference_at(ref, begin, end, j, s));
      e.per_curve_max[k] = std::max(e.per_curve_max[k], d);
      e.max = std::max(e.max, d);
      e.mean += d;
      ++n;
    }
  }
  if (n) e.mean /= double(n);
  return e;
}

double rk4_evaluations_for_error(const std::vector<AccuracyRow>& rows, const std::string& field, double error,
                                 bool mean) {
  auto err = [mean](const AccuracyRow& r) { return mean ? r.mean_error : r.max_error; };
  std::vector<const AccuracyRow*> rk4;
  for (const auto& r : rows)
    if (r.field == field && r.integrator == "rk4" && err(r) > 0) rk4.push_back(&r);
  std::sort(rk4.begin(), rk4.end(), [](auto* a, auto* b) { return a->evaluations < b->evaluations; });
  for (std::size_t i = 0; i + 1 < rk4.size(); ++i) {
    const AccuracyRow &a = *rk4[i], &b = *rk4[i + 1];
    if ((err(a) - error) * (err(b) - error) > 0) continue;  // not bracketed
    double t = (std::log(error) - std::log(err(a))) / (std::log(err(b)) - std::log(err(a)));
    return std::exp(std::log(double(a.evaluations)) + t * (std::log(double(b.evaluations)) - std::log(double(a.evaluations))));
  }
  return 0;
}

}  // namespace flowscene

#include "shape/thick_line.h"

#include "util/errors.h"
#include "util/hash.h"

#include <algorithm>
#include <bit>
#include <cmath>

namespace flowscene {

StripeHash parse_stripe_hash(const std::string& name) {
  if (name == "random") return StripeHash::random;
  if (name == "index") return StripeHash::index;
  if (name == "seed_position") return StripeHash::seed_position;
  if (name == "speed") return StripeHash::speed;
  throw UsageError("unknown stripe hash '" + name + "' (random, index, seed_position, speed)");
}

CurveFrames rotation_minimizing_frames(const CurveSet& curves, std::size_t curve) {
  const std::size_t b = curves.begin(curve), n = curves.end(curve) - b;
  CurveFrames f;
  f.tangent.resize(n), f.u.resize(n), f.v.resize(n);
  if (n == 0) return f;
  const auto x = [&](std::size_t i) { return curves.positions[b + i]; };
  // Tangents: central differences (one-sided at the ends); where the points
  // repeat, the nearest real tangent before (or else after) it.
  std::vector<char> real(n, 0);
  for (std::size_t i = 0; i < n; ++i) {
    const Vec3 d = x(std::min(i + 1, n - 1)) - x(i > 0 ? i - 1 : 0);
    real[i] = length(d) > 0;
    f.tangent[i] = real[i] ? normalize(d) : Vec3{0, 0, 1};
  }
  const auto first = std::find(real.begin(), real.end(), 1);
  if (first != real.end()) {
    Vec3 last = f.tangent[std::size_t(first - real.begin())];
    for (std::size_t i = 0; i < n; ++i) real[i] ? void(last = f.tangent[i]) : void(f.tangent[i] = last);
  }
  Vec3 e1, e2;
  frame_around(f.tangent[0], e1, e2);
  f.u[0] = e1;
  // Double reflection (Wang et al. 2008, algorithm 1): reflect the frame in the
  // plane bisecting x_i x_{i+1}, then in the plane that takes the reflected
  // tangent onto t_{i+1}. Rotation-minimizing to O(h^4) per step.
  for (std::size_t i = 0; i + 1 < n; ++i) {
    const Vec3 v1 = x(i + 1) - x(i);
    const double c1 = dot(v1, v1);
    if (!(c1 > 0)) {
      f.u[i + 1] = f.u[i];
      continue;
    }
    const Vec3 rl = f.u[i] - v1 * (2.0 / c1 * dot(v1, f.u[i]));
    const Vec3 tl = f.tangent[i] - v1 * (2.0 / c1 * dot(v1, f.tangent[i]));
    const Vec3 v2 = f.tangent[i + 1] - tl;
    const double c2 = dot(v2, v2);
    Vec3 r = c2 > 0 ? rl - v2 * (2.0 / c2 * dot(v2, rl)) : rl;
    r = r - f.tangent[i + 1] * dot(r, f.tangent[i + 1]);  // keep it exactly perpendicular
    f.u[i + 1] = length(r) > 1e-12 ? normalize(r) : f.u[i];
  }
  for (std::size_t i = 0; i < n; ++i) f.v[i] = cross(f.tangent[i], f.u[i]);
  return f;
}

std::vector<int> curve_stripes(const CurveSet& curves, const ThickLineParams& p) {
  const std::size_t n = curves.curves();
  std::vector<int> stripe(n, 0);
  if (p.hash == StripeHash::speed) {
    // The speed where each line was seeded (its point of least |arc length|).
    std::vector<double> q(n, 0.0);
    double lo = 1e300, hi = -1e300;
    for (std::size_t c = 0; c < n; ++c) {
      if (curves.begin(c) == curves.end(c)) continue;
      std::size_t best = curves.begin(c);
      for (std::size_t i = curves.begin(c); i < curves.end(c); ++i)
        if (std::fabs(curves.arc_length[i]) < std::fabs(curves.arc_length[best])) best = i;
      q[c] = curves.speed[best];
      lo = std::min(lo, q[c]), hi = std::max(hi, q[c]);
    }
    for (std::size_t c = 0; c < n; ++c)
      stripe[c] = hi > lo ? std::min(p.stripes - 1, int(p.stripes * (q[c] - lo) / (hi - lo))) : 0;
    return stripe;
  }
  if (p.hash == StripeHash::index) {
    for (std::size_t c = 0; c < n; ++c) stripe[c] = int(c % std::size_t(p.stripes));
    return stripe;
  }
  for (std::size_t c = 0; c < n; ++c) {
    std::uint64_t h = mix64(p.rng_seed + 0x9e3779b97f4a7c15ULL * (c + 1));
    if (p.hash == StripeHash::seed_position && c < curves.seeds.size()) {
      const Point3 s = curves.seeds[c];
      h = mix64(p.rng_seed ^ std::bit_cast<std::uint64_t>(s.x));
      h = mix64(h ^ std::bit_cast<std::uint64_t>(s.y));
      h = mix64(h ^ std::bit_cast<std::uint64_t>(s.z));
    }
    stripe[c] = int(h % std::uint64_t(p.stripes));
  }
  return stripe;
}

std::vector<std::array<double, 2>> disc_mask(const ThickLineParams& p) {
  const double h = p.mask_spacing > 0 ? p.mask_spacing : p.radius / 3;
  const int m = int(std::floor(p.radius / h));
  std::vector<std::array<double, 2>> mask;
  for (int j = -m; j <= m; ++j)
    for (int i = -m; i <= m; ++i) {
      const double a = i * h, b = j * h;
      if (a * a + b * b <= p.radius * p.radius * (1 + 1e-12)) mask.push_back({a, b});
    }
  return mask;
}

ThickLineBundle make_thick_line_bundle(const CurveSet& medial, const ThickLineParams& p) {
  ThickLineBundle out;
  out.mask = disc_mask(p);
  const std::vector<int> stripe = curve_stripes(medial, p);
  const Vec3 light = normalize(p.light);
  for (std::size_t c = 0; c < medial.curves(); ++c) {
    const std::size_t b = medial.begin(c), n = medial.end(c) - b;
    if (n < 2) continue;
    const CurveFrames f = rotation_minimizing_frames(medial, c);
    std::vector<double> s(n, 0.0);  // arc length from the line's start
    for (std::size_t i = 1; i < n; ++i) s[i] = s[i - 1] + distance(medial.positions[b + i], medial.positions[b + i - 1]);
    for (const auto& [a, bb] : out.mask) {
      const double rho = std::hypot(a, bb);
      for (std::size_t i = 0; i < n; ++i) {
        const Vec3 offset = f.u[i] * a + f.v[i] * bb;
        out.strips.positions.push_back(medial.positions[b + i] + offset);
        out.strips.arc_length.push_back(s[i]);
        out.strips.speed.push_back(medial.speed[b + i]);
        out.trace_id.push_back(float(trace_id_of(stripe[c], a / p.radius, p)));
        out.trace_id2.push_back(float(trace_id2_of(bb / p.radius)));
        out.trace_param.push_back(float(trace_param_of(s[i], p.segment_length)));
        out.alpha.push_back(float(radial_alpha(rho, p.radius, p.edge) * along_alpha(s[i], s[n - 1], p.end_fade)));
        out.normal.push_back(p.normal == NormalMode::light_tangent || !(rho > 0)
                                 ? light_tangent_normal(light, f.tangent[i], f.u[i])
                                 : offset / rho);
      }
      out.strips.offsets.push_back(std::uint32_t(out.strips.positions.size()));
      out.strips.seeds.push_back(medial.seeds[c]);
      out.strips.termination.push_back(medial.termination[c]);
      out.strips.termination_start.push_back(medial.termination_start[c]);
      out.medial.push_back(std::uint32_t(c));
    }
  }
  out.strips.time.assign(out.strips.points(), 0.0);
  return out;
}

}  // namespace flowscene

// Volume LIC (seed 000, eqs. 1-4, with Stalling & Hege's fast LIC) on flows whose
// answer is known: straight flows, constant and linear noise, the tornado.
#include "volume/lic.h"

#include "analytic_fields.h"
#include "field/builtin_fields.h"
#include "util/errors.h"

#include <gtest/gtest.h>
#include <tbb/global_control.h>

#include <algorithm>
#include <cmath>
#include <cstring>
#include <limits>
#include <string>
#include <vector>

namespace flowscene {
namespace {

using testing::constant_grid;

// Pearson correlation of value[n] and value[n + offset] over the voxels `use` accepts.
template <typename Accept>
double correlation(const LicVolume& lic, int di, int dj, int dk, Accept use) {
  const VoxelLattice& l = lic.lattice;
  double sa = 0, sb = 0, saa = 0, sbb = 0, sab = 0;
  long long n = 0;
  for (int k = 0; k < l.nz; ++k)
    for (int j = 0; j < l.ny; ++j)
      for (int i = 0; i < l.nx; ++i) {
        const int i2 = i + di, j2 = j + dj, k2 = k + dk;
        if (i2 < 0 || j2 < 0 || k2 < 0 || i2 >= l.nx || j2 >= l.ny || k2 >= l.nz) continue;
        if (!use(i, j, k) || !use(i2, j2, k2)) continue;
        const double a = lic.value[l.index(i, j, k)], b = lic.value[l.index(i2, j2, k2)];
        sa += a, sb += b, saa += a * a, sbb += b * b, sab += a * b;
        ++n;
      }
  const double ma = sa / n, mb = sb / n;
  return (sab / n - ma * mb) / std::sqrt((saa / n - ma * ma) * (sbb / n - mb * mb));
}

TEST(VolumeLic, StraightFlowSmearsAlongNotAcross) {
  // 64^3 voxels of uniform flow along +x; white noise, Hann, L = 10.
  const UniformGrid g = constant_grid(65, 1.0 / 64, {1, 0, 0});
  LicParams p;
  p.voxel_size = 1.0 / 64;
  p.length_voxels = 10;
  const LicVolume lic = compute_volume_lic(g, p);
  ASSERT_EQ(lic.lattice.nx, 64);
  // Voxels whose window lies inside the lattice.
  auto interior = [](int i, int, int) { return i > 11 && i < 52; };
  const double along = correlation(lic, 1, 0, 0, interior);
  const double across_y = correlation(lic, 0, 1, 0, interior);
  const double across_z = correlation(lic, 0, 0, 1, interior);
  // Measured: along 0.984, across y -0.005, across z -0.005. Along is what a Hann
  // window of half-width L shifted by one voxel keeps of its own correlation:
  // int w(x) w(x + 1) dx / int w(x)^2 dx = 0.984 for L = 10.
  EXPECT_GT(along, 0.95);
  EXPECT_LT(std::fabs(across_y), 0.05);
  EXPECT_LT(std::fabs(across_z), 0.05);
  // Fast LIC: a streamline covers its whole row of a brick, each voxel once.
  EXPECT_EQ(lic.voxel_visits, (long long)lic.lattice.count());
  EXPECT_LE(lic.streamlines, (long long)lic.lattice.count() / 16);
}

TEST(VolumeLic, SlantedFlowSmearsAlongNotAcross) {
  // Flow along (1, 0.5, 0.25): lines cross faces, edges and corners at every angle and
  // voxels get several crossings. (4, 2, 1) is along the flow, 4.6 voxels on;
  // (-1, 2, 0) and (0, 1, -2) are across it, 2.2 voxels off.
  const UniformGrid g = constant_grid(65, 1.0 / 64, {1, 0.5f, 0.25f});
  LicParams p;
  p.voxel_size = 1.0 / 64;
  p.length_voxels = 10;
  const LicVolume lic = compute_volume_lic(g, p);
  auto interior = [](int i, int j, int k) { return i > 10 && i < 53 && j > 10 && j < 53 && k > 10 && k < 53; };
  const double along = correlation(lic, 4, 2, 1, interior);
  const double across_a = correlation(lic, -1, 2, 0, interior);
  const double across_b = correlation(lic, 0, 1, -2, interior);
  // Measured: along 0.686 (a Hann window shifted by 4.6 of L = 10 voxels keeps
  // 0.706), across 0.003 and 0.002.
  EXPECT_GT(along, 0.6);
  EXPECT_LT(std::fabs(across_a), 0.2);
  EXPECT_LT(std::fabs(across_b), 0.2);
}

// Eq. 4 for one voxel the slow way: trace from its centre L voxels each way, weight
// every step by Hann's integral over it. Independent of the library's fast scheme.
double direct_hann_lic(const UniformGrid& g, const VoxelLattice& l, const std::vector<float>& noise, int i, int j,
                       int k, double L) {
  const double pi = std::acos(-1.0);
  auto K = [&](double x) { return 0.5 * x + L / (2 * pi) * std::sin(pi * x / L); };
  const int n[3] = {l.nx, l.ny, l.nz};
  double num = 0, den = 0;
  for (double sign : {1.0, -1.0}) {
    double q[3] = {i + 0.5, j + 0.5, k + 0.5}, s = 0;
    for (int step = 0; step < 10000 && s < L; ++step) {
      const Sample smp = g.sample({l.origin.x + (q[0] - 0.5) * l.voxel, l.origin.y + (q[1] - 0.5) * l.voxel,
                                   l.origin.z + (q[2] - 0.5) * l.voxel});
      const double speed = length(smp.v);
      if (smp.status != SampleStatus::ok || speed == 0) break;
      const double d[3] = {sign * smp.v.x / speed, sign * smp.v.y / speed, sign * smp.v.z / speed};
      int c[3];
      bool inside = true;
      double t = 1e300;
      for (int a = 0; a < 3; ++a) {
        c[a] = int(std::floor(q[a] + (d[a] < 0 ? -1e-12 : 1e-12)));
        inside = inside && c[a] >= 0 && c[a] < n[a];
        if (d[a] != 0) t = std::min(t, ((d[a] > 0 ? c[a] + 1 : c[a]) - q[a]) / d[a]);
      }
      if (!inside) break;
      const double w = K(std::min(s + t, L)) - K(s);
      num += noise[l.index(c[0], c[1], c[2])] * w;
      den += w;
      for (int a = 0; a < 3; ++a) q[a] += d[a] * t;
      s += t;
    }
  }
  return den > 0 ? num / den : noise[l.index(i, j, k)];
}

TEST(VolumeLic, FastLicAgreesWithPerVoxelTracing) {
  // Fast LIC centres each voxel's value on the crossings of streamlines traced from
  // other voxels, not on a streamline through its own centre: close to eq. 4 per
  // voxel but not equal.
  const UniformGrid g = make_builtin_field("tornado", {{"res", "32"}});
  LicParams p;
  p.voxel_size = 1.0 / 32;
  p.length_voxels = 8;
  const LicVolume lic = compute_volume_lic(g, p);
  const std::vector<float> noise = make_lic_noise(g, p);
  const VoxelLattice& l = lic.lattice;
  double sa = 0, sb = 0, saa = 0, sbb = 0, sab = 0, diff = 0;
  long long n = 0;
  for (int k = 0; k < l.nz; ++k)
    for (int j = 0; j < l.ny; ++j)
      for (int i = 0; i < l.nx; ++i) {
        const double a = lic.value[l.index(i, j, k)], b = direct_hann_lic(g, l, noise, i, j, k, p.length_voxels);
        sa += a, sb += b, saa += a * a, sbb += b * b, sab += a * b, diff += std::fabs(a - b);
        ++n;
      }
  const double ma = sa / n, mb = sb / n;
  const double corr = (sab / n - ma * mb) / std::sqrt((saa / n - ma * ma) * (sbb / n - mb * mb));
  // Measured: correlation 0.925, mean |difference| 0.026 where the values' standard
  // deviation is 0.094.
  EXPECT_GT(corr, 0.88);
  EXPECT_LT(diff / n, 0.04);
}

TEST(VolumeLic, BoxKernelOfConstantNoiseIsConstant) {
  // Sparse noise with density 1 is 1 everywhere; eq. 4 of a constant is that constant
  // whatever the curve, the clipping at its ends and the averaging over crossings.
  const UniformGrid g = make_builtin_field("tornado", {{"res", "32"}});
  for (LicKernel kernel : {LicKernel::box, LicKernel::hann, LicKernel::custom}) {
    LicParams p;
    p.voxel_size = 1.0 / 32;
    p.length_voxels = 8;
    p.kernel = kernel;
    p.custom_weights = {0.2, 1.0, 0.5, 0.1};
    p.noise = LicNoise::sparse;
    p.spot_density = 1.0;
    const LicVolume lic = compute_volume_lic(g, p);
    ASSERT_GT(lic.voxel_visits, 0);
    float worst = 0;
    for (float v : lic.value) worst = std::max(worst, std::fabs(v - 1.0f));
    EXPECT_LE(worst, kernel == LicKernel::box ? 0.0f : 1e-6f) << int(kernel);
  }
}

// Noise that rises linearly along x.
std::vector<float> ramp_noise(const VoxelLattice& l) {
  std::vector<float> noise(l.count());
  for (int k = 0; k < l.nz; ++k)
    for (int j = 0; j < l.ny; ++j)
      for (int i = 0; i < l.nx; ++i) noise[l.index(i, j, k)] = float(i) / float(l.nx - 1);
  return noise;
}

TEST(VolumeLic, SymmetricKernelsOfLinearNoiseGiveTheCentre) {
  // Along an x-flow the window is symmetric about the voxel centre, so any symmetric
  // kernel's weighted mean of a linear ramp is the ramp at the centre: checks the
  // kernel integrals over segments (Hann's running sums of cos and sin included).
  const UniformGrid g = constant_grid(65, 1.0 / 64, {1, 0, 0});
  for (LicKernel kernel : {LicKernel::hann, LicKernel::box, LicKernel::custom}) {
    for (double L : {10.0, 7.3}) {
      LicParams p;
      p.voxel_size = 1.0 / 64;
      p.length_voxels = L;
      p.kernel = kernel;
      p.custom_weights = {0.0, 0.3, 1.0, 0.3, 0.0};
      const VoxelLattice l = VoxelLattice::covering(g.bounds(), p.voxel_size, "test", 0);
      const std::vector<float> noise = ramp_noise(l);
      const LicVolume lic = compute_volume_lic_with_noise(g, p, noise);
      double worst = 0;
      for (int k = 0; k < l.nz; k += 7)
        for (int j = 0; j < l.ny; ++j)
          for (int i = 12; i < l.nx - 12; ++i)
            worst = std::max(worst, std::fabs(double(lic.value[l.index(i, j, k)]) - noise[l.index(i, j, k)]));
      EXPECT_LT(worst, 1e-5) << "kernel " << int(kernel) << " L " << L;
    }
  }
}

TEST(VolumeLic, TruncatedHannWindowAtTheLatticeEnd) {
  // At the last voxel along an x-flow only the backward half of the window exists:
  // the value is the Hann-weighted mean over s in [-L, 1/2] (the voxel's own half
  // included), computed here directly by integrating over each voxel.
  const UniformGrid g = constant_grid(65, 1.0 / 64, {1, 0, 0});
  LicParams p;
  p.voxel_size = 1.0 / 64;
  p.length_voxels = 10;
  const VoxelLattice l = VoxelLattice::covering(g.bounds(), p.voxel_size, "test", 0);
  const std::vector<float> noise = ramp_noise(l);
  const LicVolume lic = compute_volume_lic_with_noise(g, p, noise);
  const double L = p.length_voxels, pi = std::acos(-1.0);
  auto K = [&](double x) { return 0.5 * x + L / (2 * pi) * std::sin(pi * x / L); };  // Hann's antiderivative
  double num = 0, den = 0;
  for (int i = 0; i < l.nx; ++i) {
    const double a = std::max(i - (l.nx - 1) - 0.5, -L), b = std::min(i - (l.nx - 1) + 0.5, L);
    if (b <= a) continue;
    num += noise[l.index(i, 0, 0)] * (K(b) - K(a));
    den += K(b) - K(a);
  }
  EXPECT_NEAR(lic.value[l.index(l.nx - 1, 5, 5)], num / den, 1e-6);
}

TEST(VolumeLic, CustomKernelSampledFromHannMatchesHann) {
  // The custom kernel's direct sums against Hann's running sums, on curved lines.
  const UniformGrid g = make_builtin_field("tornado", {{"res", "32"}});
  LicParams p;
  p.voxel_size = 1.0 / 32;
  p.length_voxels = 6;
  const LicVolume hann = compute_volume_lic(g, p);
  p.kernel = LicKernel::custom;
  const int m = 401;
  const double pi = std::acos(-1.0);
  for (int n = 0; n < m; ++n) p.custom_weights.push_back(0.5 * (1 + std::cos(pi * (2.0 * n / (m - 1) - 1))));
  const LicVolume custom = compute_volume_lic(g, p);
  ASSERT_EQ(hann.voxel_visits, custom.voxel_visits);
  double worst = 0;
  for (std::size_t n = 0; n < hann.value.size(); ++n)
    worst = std::max(worst, std::fabs(double(hann.value[n]) - custom.value[n]));
  // Linear interpolation between 401 samples is within 1e-5 of Hann's integral.
  // Measured: 4e-6.
  EXPECT_LT(worst, 1e-4);
}

TEST(VolumeLic, SameBytesForAnyThreadCount) {
  const UniformGrid g = make_builtin_field("tornado", {{"res", "32"}});
  for (LicNoise noise : {LicNoise::white, LicNoise::multi_frequency}) {
    LicParams p;
    p.voxel_size = 1.0 / 40;  // 40^3 voxels: more than one brick per axis, the last partial
    p.length_voxels = 12;
    p.noise = noise;
    LicVolume one, two;
    {
      tbb::global_control c(tbb::global_control::max_allowed_parallelism, 1);
      one = compute_volume_lic(g, p);
    }
    {
      tbb::global_control c(tbb::global_control::max_allowed_parallelism, 2);
      two = compute_volume_lic(g, p);
    }
    ASSERT_EQ(one.value.size(), two.value.size());
    EXPECT_EQ(std::memcmp(one.value.data(), two.value.data(), one.value.size() * sizeof(float)), 0);
    EXPECT_EQ(one.keep, two.keep);
    EXPECT_EQ(one.streamlines, two.streamlines);
    EXPECT_EQ(one.voxel_visits, two.voxel_visits);
    // Fast LIC: far fewer streamlines than voxels.
    EXPECT_LT(one.streamlines, (long long)one.lattice.count() / 4);
  }
}

TEST(VolumeLic, MaskKeepsFastVoxelsAndGridMatches) {
  const UniformGrid g = make_builtin_field("tornado", {{"res", "32"}});
  LicParams p;
  p.voxel_size = 1.0 / 32;
  p.length_voxels = 2;
  p.kernel = LicKernel::box;
  p.noise = LicNoise::sparse;
  p.spot_density = 0.02;  // many kept voxels see no spot: value 0
  p.mask_low = 0.5;
  const LicVolume lic = compute_volume_lic(g, p);
  const VoxelLattice& l = lic.lattice;
  std::vector<double> speed(l.count());
  double max_speed = 0;
  for (int k = 0; k < l.nz; ++k)
    for (int j = 0; j < l.ny; ++j)
      for (int i = 0; i < l.nx; ++i) {
        const Sample s = g.sample(l.centre(i, j, k));
        speed[l.index(i, j, k)] = s.status == SampleStatus::ok ? length(s.v) : 0.0;
        max_speed = std::max(max_speed, speed[l.index(i, j, k)]);
      }
  long long kept = 0, kept_zero = 0;
  for (std::size_t n = 0; n < l.count(); ++n) {
    const double f = speed[n] / max_speed;
    if (std::fabs(f - 0.5) > 1e-9) {
      EXPECT_EQ(lic.keep[n], f >= 0.5 ? 1 : 0) << n;
    }
    if (!lic.keep[n]) {
      EXPECT_EQ(lic.value[n], 0.0f);
    }
    kept += lic.keep[n];
    kept_zero += lic.keep[n] && lic.value[n] == 0.0f;
  }
  EXPECT_GT(kept, 0);
  EXPECT_LT(kept, (long long)l.count());
  ASSERT_GT(kept_zero, 0);
  const auto grid = make_lic_grid(lic);
  EXPECT_EQ(grid->getName(), "lic");
  EXPECT_EQ((long long)grid->activeVoxelCount(), kept);
}

TEST(VolumeLic, ZeroFieldKeepsTheNoise) {
  const UniformGrid g = constant_grid(17, 1.0 / 16, {0, 0, 0});
  LicParams p;
  p.voxel_size = 1.0 / 16;
  const LicVolume lic = compute_volume_lic(g, p);
  const std::vector<float> noise = make_lic_noise(g, p);
  EXPECT_EQ(lic.streamlines, 0);
  EXPECT_EQ(lic.value, noise);  // eq. 4 over a streamline of length 0
  // With no speed anywhere, multi-frequency noise is the white noise (finest octave).
  p.noise = LicNoise::multi_frequency;
  EXPECT_EQ(make_lic_noise(g, p), noise);
}

TEST(VolumeLic, NanHolesEndStreamlinesCleanly) {
  UniformGrid g = make_builtin_field("tornado", {{"res", "32"}});
  const float nan = std::numeric_limits<float>::quiet_NaN();
  for (int k = 0; k < 32; ++k)
    for (int j = 0; j < 32; ++j)
      for (int i = 0; i < 32; ++i)
        if ((i / 4 + j / 4 + k / 4) % 3 == 0 || (i > 12 && i < 16)) g.set_node(i, j, k, {nan, 0, 0});
  LicParams p;
  p.voxel_size = 1.0 / 32;
  p.length_voxels = 10;
  for (LicKernel kernel : {LicKernel::box, LicKernel::hann}) {
    p.kernel = kernel;
    const LicVolume lic = compute_volume_lic(g, p);
    EXPECT_GT(lic.streamlines, 0);
    for (float v : lic.value) {
      ASSERT_TRUE(std::isfinite(v));
      ASSERT_GE(v, 0.0f);
      ASSERT_LE(v, 1.0f);
    }
  }
}

TEST(VolumeLic, NoiseKinds) {
  const UniformGrid g = make_builtin_field("tornado", {{"res", "32"}});
  LicParams p;
  p.voxel_size = 1.0 / 32;
  p.noise = LicNoise::sparse;
  const std::vector<float> sparse = make_lic_noise(g, p);
  const double spots = double(std::count(sparse.begin(), sparse.end(), 1.0f)) / double(sparse.size());
  EXPECT_EQ(std::count(sparse.begin(), sparse.end(), 0.0f) + std::count(sparse.begin(), sparse.end(), 1.0f),
            (long)sparse.size());
  EXPECT_NEAR(spots, 0.05, 0.006);  // 5 sigma for 32^3 voxels
  p.noise = LicNoise::multi_frequency;
  const std::vector<float> multi = make_lic_noise(g, p);
  for (float v : multi) {
    ASSERT_GE(v, 0.0f);
    ASSERT_LE(v, 1.0f);
  }
  p.seed = 2;
  EXPECT_NE(make_lic_noise(g, p), multi);
}

TEST(VolumeLic, ReportsProgress) {
  const UniformGrid g = make_builtin_field("tornado", {{"res", "32"}});
  LicParams p;
  p.voxel_size = 1.0 / 32;
  std::vector<double> seen;
  compute_volume_lic(g, p, [&](std::string_view stage, double f) {
    EXPECT_EQ(stage, "lic");
    seen.push_back(f);
  });
  ASSERT_GE(seen.size(), 2u);
  EXPECT_TRUE(std::is_sorted(seen.begin(), seen.end()));
  EXPECT_EQ(seen.back(), 1.0);
}

TEST(VolumeLic, BadParametersThrow) {
  const UniformGrid g = constant_grid(9, 1.0 / 8, {1, 0, 0});
  auto run = [&](auto change) {
    LicParams p;
    p.voxel_size = 1.0 / 8;
    change(p);
    compute_volume_lic(g, p);
  };
  EXPECT_THROW(run([](LicParams& p) { p.voxel_size = 0; }), UsageError);
  EXPECT_THROW(run([](LicParams& p) { p.voxel_size = -1; }), UsageError);
  EXPECT_THROW(run([](LicParams& p) { p.length_voxels = 0; }), UsageError);
  EXPECT_THROW(run([](LicParams& p) { p.length_voxels = 10001; }), UsageError);
  EXPECT_THROW(run([](LicParams& p) { p.length_voxels = std::nan(""); }), UsageError);
  EXPECT_THROW(run([](LicParams& p) { p.spot_density = 0; }), UsageError);
  EXPECT_THROW(run([](LicParams& p) { p.spot_density = 1.5; }), UsageError);
  EXPECT_THROW(run([](LicParams& p) { p.kernel = LicKernel::custom, p.custom_weights = {1.0}; }), UsageError);
  EXPECT_THROW(run([](LicParams& p) { p.kernel = LicKernel::custom, p.custom_weights = {1.0, -2.0, 0.5}; }),
               UsageError);
  EXPECT_THROW(run([](LicParams& p) { p.mask_low = 1.5; }), UsageError);
  EXPECT_NO_THROW(run([](LicParams& p) { p.kernel = LicKernel::custom, p.custom_weights = {1.0, 1.0}; }));
  EXPECT_NO_THROW(run([](LicParams& p) { p.length_voxels = 10000; }));
  LicParams p;
  p.voxel_size = 1.0 / 8;
  EXPECT_THROW(compute_volume_lic_with_noise(g, p, std::vector<float>(7)), UsageError);
}

}  // namespace
}  // namespace flowscene

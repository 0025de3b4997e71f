#include "volume/lic.h"

#include "util/hash.h"

#include "field/uniform_grid.h"
#include "util/errors.h"

#include <tbb/blocked_range.h>
#include <tbb/parallel_for.h>

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <limits>
#include <mutex>
#include <numbers>
#include <optional>
#include <string>
#include <utility>

namespace flowscene {
namespace {

// Bricks of kBrick^3 voxels are the unit of parallel work: one task per brick, so
// nothing depends on scheduling. Each streamline runs L voxels past the brick at
// both ends only to gather noise; bricks of 32 waste less of that than 16 (the
// 128^3 benchmark runs about 15% faster) and still make 64 tasks there.
constexpr int kBrick = 32;
// The summed crossing shares (below) a voxel needs before it is no longer a seed:
// about one crossing near its centre, so a clipped corner does not count.
constexpr double kCoverage = 0.7;
// Crossings are recorded up to this arc length (voxels) from the seed, so that a
// closed orbit inside a brick ends; a straight line crosses a brick in at most
// 32 sqrt(3) = 55 voxels.
constexpr double kRecordArc = 64;
// A voxel's centre is at most this far from any point of it (voxel units).
constexpr double kHalfDiagonal = 0.8660254037844386;
// Multi-frequency noise: spots of 1, 2, 4 and 8 voxels.
constexpr int kOctaves = 4;

void check_params(const LicParams& p) {
  if (!(p.voxel_size > 0) || !std::isfinite(p.voxel_size)) throw UsageError("lic: voxel_size must be positive");
  if (!(p.length_voxels > 0 && p.length_voxels <= 10000))
    throw UsageError("lic: length_voxels must be in (0, 10000]");
  if (!(p.spot_density > 0 && p.spot_density <= 1)) throw UsageError("lic: spot_density must be in (0, 1]");
  if (std::isnan(p.mask_low) || p.mask_low > 1)
    throw UsageError("lic: mask_low must be at most 1 (below 0 keeps every voxel)");
  if (p.kernel != LicKernel::custom) return;
  const std::vector<double>& w = p.custom_weights;
  if (w.size() < 2) throw UsageError("lic: a custom kernel needs at least 2 weights");
  double sum = 0;
  for (double x : w) {
    if (!std::isfinite(x)) throw UsageError("lic: custom kernel weights must be finite");
    sum += x;
  }
  // Eq. 4 divides by the summed weights: the kernel's integral (trapezoids between
  // the samples) must be positive, not just the sum.
  if (!(sum > 0) || !(sum - 0.5 * (w.front() + w.back()) > 0))
    throw UsageError("lic: custom kernel weights must have a positive sum (and integral over [-L, L])");
}

std::uint64_t octave_key(std::uint64_t seed, int octave) {
  return mix64(seed + 0x9e3779b97f4a7c15ULL * std::uint64_t(octave + 1));
}

// Value noise with spots of `spot` voxels: hashed values on a lattice `spot` voxels
// apart, smoothstep-interpolated at the voxel centre (smoothstep keeps more contrast
// than linear weights). spot = 1 is the white noise of the voxel itself.
double value_noise(int i, int j, int k, int spot, std::uint64_t key) {
  if (spot == 1) return hash01(i, j, k, key);
  const int ijk[3] = {i, j, k};
  std::int64_t base[3];
  double w[3];
  for (int a = 0; a < 3; ++a) {
    const double x = (ijk[a] + 0.5) / spot - 0.5;
    const double f = std::floor(x), t = x - f;
    base[a] = std::int64_t(f);
    w[a] = t * t * (3 - 2 * t);
  }
  double sum = 0;
  for (int c = 0; c < 8; ++c) {
    const int bx = c & 1, by = (c >> 1) & 1, bz = c >> 2;
    const double weight = (bx ? w[0] : 1 - w[0]) * (by ? w[1] : 1 - w[1]) * (bz ? w[2] : 1 - w[2]);
    sum += weight * hash01(base[0] + bx, base[1] + by, base[2] + bz, key);
  }
  return sum;
}

// |v| / max|v| at every voxel centre (0 where the sample is not ok, and everywhere
// when the field is zero). Parallel over z-slices, each voxel written once.
std::vector<double> speed_fractions(const Field& field, const VoxelLattice& l) {
  std::vector<double> speed(l.count());
  tbb::parallel_for(0, l.nz, [&](int k) {
    for (int j = 0; j < l.ny; ++j)
      for (int i = 0; i < l.nx; ++i) {
        const Sample s = field.sample(l.centre(i, j, k));
        const double v = s.status == SampleStatus::ok ? length(s.v) : 0.0;
        speed[l.index(i, j, k)] = std::isfinite(v) ? v : 0.0;
      }
  });
  double max_speed = 0;
  for (double v : speed) max_speed = std::max(max_speed, v);
  for (double& v : speed) v = max_speed > 0 ? v / max_speed : 0.0;
  return speed;
}

std::vector<float> lattice_noise(const VoxelLattice& l, const std::vector<double>& fraction, const LicParams& p) {
  std::vector<float> noise(l.count());
  std::uint64_t keys[kOctaves];
  for (int o = 0; o < kOctaves; ++o) keys[o] = octave_key(p.seed, o);
  tbb::parallel_for(0, l.nz, [&](int k) {
    for (int j = 0; j < l.ny; ++j)
      for (int i = 0; i < l.nx; ++i) {
        const std::size_t n = l.index(i, j, k);
        double v = 0;
        switch (p.noise) {
          case LicNoise::white: v = hash01(i, j, k, keys[0]); break;
          case LicNoise::sparse: v = hash01(i, j, k, keys[0]) < p.spot_density ? 1.0 : 0.0; break;
          case LicNoise::multi_frequency: {
            // Kiu & Banks 1996: the noise frequency follows the speed. The speed
            // fraction picks a point between octaves; the two nearest are blended.
            const double q = std::clamp(fraction[n], 0.0, 1.0) * (kOctaves - 1);
            const int o = std::min(int(q), kOctaves - 2);
            const double w = q - o;
            v = (1 - w) * value_noise(i, j, k, 1 << o, keys[o]);
            if (w > 0) v += w * value_noise(i, j, k, 2 << o, keys[o + 1]);
            break;
          }
        }
        noise[n] = float(v);
      }
  });
  return noise;
}

// sin and cos of a small angle (|x| <= kSmallAngle) from their Taylor series to
// x^13 and x^12, in nested form, at a fraction of std::sin and std::cos's cost; the
// error is below 1e-13.
constexpr double kSmallAngle = 0.6;
void small_sincos(double x, double& s, double& c) {
  const double x2 = x * x;
  s = 1, c = 1;
  for (int n = 12; n >= 2; n -= 2) {
    s = 1 - x2 * (1.0 / (n * (n + 1))) * s;
    c = 1 - x2 * (1.0 / (n * (n - 1))) * c;
  }
  s *= x;
}

// A custom kernel's antiderivative: weights at s = -L + m * step, linear between.
class CustomKernel {
 public:
  CustomKernel(const std::vector<double>& weights, double L) : w_(weights), L_(L) {
    step_ = 2 * L / double(w_.size() - 1);
    cum_.assign(w_.size(), 0.0);
    for (std::size_t m = 1; m < w_.size(); ++m) cum_[m] = cum_[m - 1] + 0.5 * step_ * (w_[m - 1] + w_[m]);
  }
  // The kernel's integral from -L to x.
  double integral_to(double x) const {
    if (x <= -L_) return 0;
    if (x >= L_) return cum_.back();
    const std::size_t m = std::min(std::size_t((x + L_) / step_), w_.size() - 2);
    const double t = x - (-L_ + double(m) * step_);
    return cum_[m] + t * (w_[m] + 0.5 * t * (w_[m + 1] - w_[m]) / step_);
  }
  double total() const { return cum_.back(); }

 private:
  std::vector<double> w_, cum_;
  double L_, step_ = 1;
};

// Read-only inputs every brick shares.
struct LicInputs {
  const VoxelLattice& lattice;
  const std::vector<float>& noise;
  const std::vector<unsigned char>& keep;
  double L;  // length_voxels
  LicKernel kernel;
  const CustomKernel* custom;  // kernel = custom
};

// Voxel index range [lo, hi) per axis.
struct Brick {
  int lo[3], hi[3];
  int size(int a) const { return hi[a] - lo[a]; }
  bool contains(const int c[3]) const {
    return c[0] >= lo[0] && c[0] < hi[0] && c[1] >= lo[1] && c[1] < hi[1] && c[2] >= lo[2] && c[2] < hi[2];
  }
  int slot(const int c[3]) const { return (c[0] - lo[0]) + size(0) * ((c[1] - lo[1]) + size(1) * (c[2] - lo[2])); }
};

// One step of a streamline: its part inside one voxel.
struct Step {
  double end;     // arc length from the seed at the step's end, voxels
  float noise;    // the voxel's input noise
  int slot;       // the voxel's slot in the brick when this crossing gets a value, else -1
  double centre;  // slot >= 0: arc length of the step's point nearest the voxel centre
  double share;   // slot >= 0: the crossing's say in the voxel's value, its length less the more it misses the centre
};

// Traces one direction of a streamline. FieldT is UniformGrid where the field is
// one (sampling inlines, no virtual call per step) or Field.
template <typename FieldT>
class CellFaceTracer {
 public:
  CellFaceTracer(const FieldT& field, const LicInputs& in) : field_(field), in_(in) {
    const VoxelLattice& l = in.lattice;
    const double half = 0.5 * l.voxel;
    corner_ = l.origin - Vec3{half, half, half};
    n_[0] = l.nx, n_[1] = l.ny, n_[2] = l.nz;
    // Steps can be arbitrarily short near edges and corners; this bounds the work.
    max_steps_ = int(std::ceil(8 * (kRecordArc + in.L))) + 64;
  }

  // Seed 000, eqs. 1-3, in voxel coordinates (voxel i spans [i, i + 1)): from the
  // centre of voxel `seed`, step along sign * v / |v| to the nearest face of the
  // voxel, again and again. The direction is the field interpolated at the step's
  // start rather than eq. 2's vector of the whole voxel: a point on a face then has
  // one direction whichever voxel it is counted in, so the curve cannot bounce
  // between two voxels whose vectors point at each other. Ends where the sample is
  // not ok or the speed is 0, on leaving the lattice, or once every crossing of
  // `brick` recorded so far has L voxels of curve beyond it.
  void trace(const int seed[3], double sign, const Brick& brick, std::vector<Step>& steps) const {
    steps.clear();
    double q[3] = {seed[0] + 0.5, seed[1] + 0.5, seed[2] + 0.5};  // eq. 1
    int c[3] = {seed[0], seed[1], seed[2]};
    double s = 0, recorded_end = 0;
    int short_steps = 0;
    for (int n = 0; n < max_steps_; ++n) {
      double d[3];
      if (!direction(q, sign, d)) break;
      // A point on a face belongs to the voxel the direction points into.
      for (int a = 0; a < 3; ++a) {
        if (q[a] == c[a] && d[a] < 0) --c[a];
        else if (q[a] == c[a] + 1 && d[a] > 0) ++c[a];
      }
      if (c[0] < 0 || c[1] < 0 || c[2] < 0 || c[0] >= n_[0] || c[1] >= n_[1] || c[2] >= n_[2]) break;
      // Distance to the nearest face ahead (eq. 2's delta s); |d| = 1 so some axis moves.
      double t = std::numeric_limits<double>::infinity();
      int exit_axis = 0;
      for (int a = 0; a < 3; ++a) {
        if (d[a] == 0) continue;
        const double ta = ((d[a] > 0 ? c[a] + 1 : c[a]) - q[a]) / d[a];
        if (ta < t) t = ta, exit_axis = a;
      }
      t = std::max(t, 0.0);
      const std::size_t voxel = in_.lattice.index(c[0], c[1], c[2]);
      if (brick.contains(c) && s <= kRecordArc && in_.keep[voxel]) {
        // The crossing stands for the voxel at its point nearest the voxel centre;
        // crossings near the centre count more, ones clipping a corner hardly at all.
        const double to_centre[3] = {c[0] + 0.5 - q[0], c[1] + 0.5 - q[1], c[2] + 0.5 - q[2]};
        const double nearest = std::clamp(to_centre[0] * d[0] + to_centre[1] * d[1] + to_centre[2] * d[2], 0.0, t);
        double miss2 = 0;
        for (int a = 0; a < 3; ++a) miss2 += (to_centre[a] - d[a] * nearest) * (to_centre[a] - d[a] * nearest);
        const double share = t * std::max(0.0, 1.0 - std::sqrt(miss2) / kHalfDiagonal);
        steps.push_back({s + t, in_.noise[voxel], brick.slot(c), s + nearest, share});
        recorded_end = s + t;
      } else {
        steps.push_back({s + t, in_.noise[voxel], -1, 0.0, 0.0});  // only gathers noise
      }
      s += t;
      if (s >= recorded_end + in_.L) break;
      // Stagnation: steps of length ~0 that do not get anywhere end the curve.
      if (t < 1e-9) {
        if (++short_steps > 8) break;
      } else {
        short_steps = 0;
      }
      for (int a = 0; a < 3; ++a) q[a] = std::clamp(q[a] + d[a] * t, double(c[a]), double(c[a] + 1));
      q[exit_axis] = d[exit_axis] > 0 ? c[exit_axis] + 1 : c[exit_axis];  // exactly on the face
    }
  }

 private:
  bool direction(const double q[3], double sign, double d[3]) const {
    const double h = in_.lattice.voxel;
    const Sample smp = field_.sample({corner_.x + q[0] * h, corner_.y + q[1] * h, corner_.z + q[2] * h});
    if (smp.status != SampleStatus::ok) return false;
    const double speed = length(smp.v);
    if (!(speed > 0) || !std::isfinite(speed)) return false;
    const double f = sign / speed;
    d[0] = smp.v.x * f, d[1] = smp.v.y * f, d[2] = smp.v.z * f;
    return true;
  }

  const FieldT& field_;
  const LicInputs& in_;
  Point3 corner_;  // world position of voxel coordinates (0, 0, 0)
  int n_[3];
  int max_steps_ = 0;
};

// Seeds, traces and convolves the streamlines of one brick at a time; reused for
// the bricks of one task (its buffers only, never its results).
template <typename FieldT>
class BrickWorker {
 public:
  BrickWorker(const FieldT& field, const LicInputs& in) : tracer_(field, in), in_(in) {
    full_weight_ = in.kernel == LicKernel::box ? 2 * in.L : in.kernel == LicKernel::hann ? in.L : in.custom->total();
    // A step is at most a voxel diagonal long: sqrt(3) voxels, an angle of sqrt(3) pi / L.
    rotate_ = std::sqrt(3.0) * std::numbers::pi / in.L <= kSmallAngle;
  }

  // Fills value[] for the brick's voxels; returns {streamlines, crossings recorded}.
  std::pair<long long, long long> run(const Brick& brick, std::vector<float>& value) {
    const VoxelLattice& l = in_.lattice;
    const std::size_t n = std::size_t(brick.size(0)) * std::size_t(brick.size(1)) * std::size_t(brick.size(2));
    share_sum_.assign(n, 0.0);
    shared_value_.assign(n, 0.0);
    long long lines = 0, visits = 0;
    // Stalling & Hege 1995: seeds in a fixed order, skipping voxels that earlier
    // streamlines have covered.
    int c[3];
    for (c[2] = brick.lo[2]; c[2] < brick.hi[2]; ++c[2])
      for (c[1] = brick.lo[1]; c[1] < brick.hi[1]; ++c[1])
        for (c[0] = brick.lo[0]; c[0] < brick.hi[0]; ++c[0]) {
          const int slot = brick.slot(c);
          if (!in_.keep[l.index(c[0], c[1], c[2])] || share_sum_[std::size_t(slot)] >= kCoverage) continue;
          tracer_.trace(c, +1.0, brick, forward_);
          tracer_.trace(c, -1.0, brick, backward_);
          if (forward_.empty() || backward_.empty()) continue;  // no direction at the centre: keeps its noise
          ++lines;
          assemble();
          visits += convolve();
        }
    for (c[2] = brick.lo[2]; c[2] < brick.hi[2]; ++c[2])
      for (c[1] = brick.lo[1]; c[1] < brick.hi[1]; ++c[1])
        for (c[0] = brick.lo[0]; c[0] < brick.hi[0]; ++c[0]) {
          const std::size_t v = l.index(c[0], c[1], c[2]), slot = std::size_t(brick.slot(c));
          if (!in_.keep[v]) value[v] = 0.0f;
          else value[v] = share_sum_[slot] > 0 ? float(shared_value_[slot] / share_sum_[slot]) : in_.noise[v];
        }
    return {lines, visits};
  }

 private:
  // The streamline as segments in arc-length order: segment m spans
  // [bound_[m], bound_[m + 1]]. The seed voxel's two halves (backward and forward)
  // make one segment, centred on the voxel centre (arc length 0).
  void assemble() {
    bound_.clear(), centre_.clear(), share_.clear(), noise_.clear(), slot_.clear();
    auto add = [&](const Step& st, double centre, double share) {
      centre_.push_back(centre), share_.push_back(share), noise_.push_back(st.noise), slot_.push_back(st.slot);
    };
    for (std::size_t r = backward_.size(); r-- > 0;) bound_.push_back(-backward_[r].end);
    for (const Step& st : forward_) bound_.push_back(st.end);
    for (std::size_t r = backward_.size(); r-- > 1;) add(backward_[r], -backward_[r].centre, backward_[r].share);
    add(forward_[0], 0.0, forward_[0].share + backward_[0].share);
    for (std::size_t r = 1; r < forward_.size(); ++r) add(forward_[r], forward_[r].centre, forward_[r].share);
  }

  // Eq. 4 for every recorded crossing, centred on the crossing's point nearest the
  // voxel centre (the centre itself for the seed), over the window
  // [centre - L, centre + L] clipped to the streamline. Each segment's weight is the
  // kernel's integral over it. Box and Hann use running sums (prefix integrals along
  // the streamline), O(1) per crossing: the sliding window of Stalling & Hege. For
  // Hann, cos(pi (s - c) / L) = cos(pi s / L) cos(pi c / L) + sin(pi s / L) sin(pi c / L),
  // so prefix integrals of noise times cos and sin of pi s / L give any window. The
  // custom kernel sums the window's segments directly, O(L) per crossing.
  long long convolve() {
    const std::size_t segments = noise_.size();
    const double L = in_.L, lk = L / std::numbers::pi;
    const bool hann = in_.kernel == LicKernel::hann;
    if (in_.kernel != LicKernel::custom) {
      p0_.assign(segments + 1, 0.0);
      if (hann) {
        pc_.assign(segments + 1, 0.0), ps_.assign(segments + 1, 0.0);
        sin_.resize(segments + 1), cos_.resize(segments + 1);
        for (std::size_t m = 0; m <= segments; ++m) {
          // Rotating the previous bound's angle by the step's is cheaper than sin and
          // cos; every 32 bounds they are taken afresh so rounding cannot build up.
          if (rotate_ && m % 32 != 0) {
            double ds, dc;
            small_sincos((bound_[m] - bound_[m - 1]) / lk, ds, dc);
            sin_[m] = sin_[m - 1] * dc + cos_[m - 1] * ds;
            cos_[m] = cos_[m - 1] * dc - sin_[m - 1] * ds;
          } else {
            sin_[m] = std::sin(bound_[m] / lk), cos_[m] = std::cos(bound_[m] / lk);
          }
        }
      }
      for (std::size_t m = 0; m < segments; ++m) {
        const double nz = noise_[m];
        p0_[m + 1] = p0_[m] + nz * (bound_[m + 1] - bound_[m]);
        if (hann) {
          pc_[m + 1] = pc_[m] + nz * lk * (sin_[m + 1] - sin_[m]);
          ps_[m + 1] = ps_[m] + nz * lk * (cos_[m] - cos_[m + 1]);
        }
      }
    }
    const double first = bound_.front(), last = bound_.back();
    long long visits = 0;
    std::size_t jlo = 0, jhi = 0;  // segments holding the window's ends; both only move forward
    for (std::size_t m = 0; m < segments; ++m) {
      if (slot_[m] < 0) continue;
      const double centre = centre_[m];
      const double lo = centre - L, hi = centre + L;
      while (jlo + 1 < segments && bound_[jlo + 1] <= lo) ++jlo;
      while (jhi + 1 < segments && bound_[jhi + 1] <= hi) ++jhi;
      const bool lo_clipped = lo <= first, hi_clipped = hi >= last;
      double num = 0, den = 0;
      switch (in_.kernel) {
        case LicKernel::box: {
          const double f_lo = lo_clipped ? 0.0 : p0_[jlo] + noise_[jlo] * (lo - bound_[jlo]);
          const double f_hi = hi_clipped ? p0_[segments] : p0_[jhi] + noise_[jhi] * (hi - bound_[jhi]);
          num = f_hi - f_lo;
          den = std::min(hi, last) - std::max(lo, first);
          break;
        }
        case LicKernel::hann: {
          double sc, cc;
          if (rotate_) {  // the centre lies in segment m, at most one step past its start
            double ds, dc;
            small_sincos((centre - bound_[m]) / lk, ds, dc);
            sc = sin_[m] * dc + cos_[m] * ds, cc = cos_[m] * dc - sin_[m] * ds;
          } else {
            sc = std::sin(centre / lk), cc = std::cos(centre / lk);
          }
          // At centre +- L the basis is at a +- pi: sin = -sc, cos = -cc.
          auto prefix = [&](bool clipped, std::size_t end, std::size_t j, double x, double out[3]) {
            if (clipped) {
              out[0] = p0_[end], out[1] = pc_[end], out[2] = ps_[end];
              return;
            }
            const double nz = noise_[j];
            out[0] = p0_[j] + nz * (x - bound_[j]);
            out[1] = pc_[j] + nz * lk * (-sc - sin_[j]);
            out[2] = ps_[j] + nz * lk * (cos_[j] + cc);
          };
          double f_lo[3], f_hi[3];
          prefix(lo_clipped, 0, jlo, lo, f_lo);
          prefix(hi_clipped, segments, jhi, hi, f_hi);
          num = 0.5 * ((f_hi[0] - f_lo[0]) + cc * (f_hi[1] - f_lo[1]) + sc * (f_hi[2] - f_lo[2]));
          // The kernel's integral over the window: K(x) = x / 2 + (L / 2 pi) sin(pi x / L)
          // at x = end - centre, with sin(pi x / L) from the end's sin and cos.
          auto K = [&](double end, std::size_t at) {
            return 0.5 * (end - centre) + 0.5 * lk * (sin_[at] * cc - cos_[at] * sc);
          };
          den = (hi_clipped ? K(last, segments) : 0.5 * L) - (lo_clipped ? K(first, 0) : -0.5 * L);
          break;
        }
        case LicKernel::custom: {
          const CustomKernel& k = *in_.custom;
          for (std::size_t j = jlo; j <= jhi; ++j) {
            const double w = k.integral_to(std::min(bound_[j + 1], hi) - centre) -
                             k.integral_to(std::max(bound_[j], lo) - centre);
            num += noise_[j] * w;
            den += w;
          }
          break;
        }
      }
      const double v = den > 1e-12 * full_weight_ ? num / den : noise_[m];
      share_sum_[std::size_t(slot_[m])] += share_[m];
      shared_value_[std::size_t(slot_[m])] += share_[m] * v;
      ++visits;
    }
    return visits;
  }

  CellFaceTracer<FieldT> tracer_;
  const LicInputs& in_;
  double full_weight_ = 1;
  bool rotate_ = false;  // Hann: angles of bounds and centres by small rotations (L >= 9.1 voxels)
  std::vector<Step> forward_, backward_;
  std::vector<double> bound_, centre_, share_, p0_, pc_, ps_, sin_, cos_;
  std::vector<float> noise_;
  std::vector<int> slot_;
  std::vector<double> share_sum_, shared_value_;  // per brick voxel: summed shares, and shares times values
};

template <typename FieldT>
void convolve_bricks(const FieldT& field, const LicInputs& in, LicVolume& out, const ProgressCallback& progress) {
  const VoxelLattice& l = in.lattice;
  const int nb[3] = {(l.nx + kBrick - 1) / kBrick, (l.ny + kBrick - 1) / kBrick, (l.nz + kBrick - 1) / kBrick};
  const std::size_t bricks = std::size_t(nb[0]) * std::size_t(nb[1]) * std::size_t(nb[2]);
  const int n[3] = {l.nx, l.ny, l.nz};
  std::vector<std::pair<long long, long long>> work(bricks);
  std::mutex progress_mutex;
  std::size_t done = 0;
  double reported = 0;
  if (progress) progress("lic", 0.0);
  tbb::parallel_for(tbb::blocked_range<std::size_t>(0, bricks, 1), [&](const tbb::blocked_range<std::size_t>& r) {
    BrickWorker<FieldT> worker(field, in);
    for (std::size_t b = r.begin(); b != r.end(); ++b) {
      const std::size_t at[3] = {b % std::size_t(nb[0]), (b / std::size_t(nb[0])) % std::size_t(nb[1]),
                                 b / (std::size_t(nb[0]) * std::size_t(nb[1]))};
      Brick brick;
      for (int a = 0; a < 3; ++a) {
        brick.lo[a] = int(at[a]) * kBrick;
        brick.hi[a] = std::min(brick.lo[a] + kBrick, n[a]);
      }
      work[b] = worker.run(brick, out.value);
      if (progress) {  // under the lock, so fractions arrive in order
        std::lock_guard lock(progress_mutex);
        const double f = double(++done) / double(bricks);
        if (f - reported >= 0.01 || done == bricks) {
          reported = f;
          progress("lic", f);
        }
      }
    }
  });
  for (const auto& [lines, visits] : work) out.streamlines += lines, out.voxel_visits += visits;
}

LicVolume run_lic(const Field& field, const LicParams& params, const VoxelLattice& lattice,
                  const std::vector<double>& fraction, const std::vector<float>& noise,
                  const ProgressCallback& progress) {
  LicVolume out;
  out.lattice = lattice;
  out.value.assign(lattice.count(), 0.0f);
  out.keep.assign(lattice.count(), 1);
  if (params.mask_low >= 0)
    for (std::size_t n = 0; n < fraction.size(); ++n) out.keep[n] = fraction[n] >= params.mask_low ? 1 : 0;
  std::optional<CustomKernel> custom;
  if (params.kernel == LicKernel::custom) custom.emplace(params.custom_weights, params.length_voxels);
  const LicInputs in{lattice, noise, out.keep, params.length_voxels, params.kernel, custom ? &*custom : nullptr};
  if (const auto* grid = dynamic_cast<const UniformGrid*>(&field))
    convolve_bricks(*grid, in, out, progress);
  else
    convolve_bricks(field, in, out, progress);
  return out;
}

}  // namespace

// The speed fractions (doubles), the noise, the convolved values and their keep
// flags, then the grid (voxel_lattice.h).
constexpr double lic_bytes_per_voxel = float_volume_bytes(8 + 4 + 4 + 1);

LicVolume compute_volume_lic(const Field& field, const LicParams& params, const ProgressCallback& progress) {
  check_params(params);
  const VoxelLattice lattice = VoxelLattice::covering(field.bounds(), params.voxel_size, "lic volume", lic_bytes_per_voxel);
  const std::vector<double> fraction = speed_fractions(field, lattice);
  return run_lic(field, params, lattice, fraction, lattice_noise(lattice, fraction, params), progress);
}

LicVolume compute_volume_lic_with_noise(const Field& field, const LicParams& params, const std::vector<float>& noise,
                                        const ProgressCallback& progress) {
  check_params(params);
  const VoxelLattice lattice = VoxelLattice::covering(field.bounds(), params.voxel_size, "lic volume", lic_bytes_per_voxel);
  if (noise.size() != lattice.count())
    throw UsageError("lic: the noise has " + std::to_string(noise.size()) + " values, the lattice " +
                     std::to_string(lattice.count()) + " voxels");
  return run_lic(field, params, lattice, speed_fractions(field, lattice), noise, progress);
}

std::vector<float> make_lic_noise(const Field& field, const LicParams& params) {
  check_params(params);
  const VoxelLattice lattice = VoxelLattice::covering(field.bounds(), params.voxel_size, "lic volume", lic_bytes_per_voxel);
  return lattice_noise(lattice, speed_fractions(field, lattice), params);
}

openvdb::FloatGrid::Ptr make_lic_grid(const LicVolume& lic) {
  // Active where kept, whatever the value: a kept 0 stays visible to the mask.
  return sparse_float_grid(lic.lattice, lic.value, "lic", [&](std::size_t n, float) { return lic.keep[n] != 0; });
}

}  // namespace flowscene

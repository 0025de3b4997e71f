#include "volume/trace_volume.h"

#include "shape/simplify.h"
#include "util/errors.h"
#include "util/floor_int.h"
#include "util/large_page_allocator.h"

#include <tbb/enumerable_thread_specific.h>
#include <tbb/parallel_for.h>
#include <tbb/task_arena.h>

#include <algorithm>
#include <bit>
#include <cmath>
#include <limits>
#include <mutex>
#include <optional>

namespace flowscene {

openvdb::GridPtrVec TraceVolume::grids() const {
  openvdb::GridPtrVec out;
  for (const openvdb::GridBase::Ptr& g : {openvdb::GridBase::Ptr(trace_id), openvdb::GridBase::Ptr(trace_id2),
                                         openvdb::GridBase::Ptr(trace_param), openvdb::GridBase::Ptr(alpha),
                                         openvdb::GridBase::Ptr(normal), openvdb::GridBase::Ptr(speed)})
    if (g) out.push_back(g);
  return out;
}

namespace {

constexpr std::uint64_t no_line = std::numeric_limits<std::uint64_t>::max();

struct KeptVertex {
  std::uint32_t index;  // into the curve set's points
  double s;             // arc length from its line's start, world units
  Vec3 u;               // the rotation-minimizing frame's U
};

// The medial lines as segments, with what each voxel's tuple is made from. Each
// line keeps only the vertices it needs to stay within `tolerance` (Douglas-
// Peucker): long chords over smooth stretches visit each voxel from fewer
// segments, and the arc length at the kept vertices stays the line's own.
struct Segments {
  std::vector<KeptVertex> vertex;    // kept vertices, line after line
  std::vector<std::uint32_t> start;  // per segment: its first vertex in `vertex` (the next one ends it)
  std::vector<std::uint32_t> curve;  // per segment: its curve
  std::vector<double> total;         // per curve: its length
  std::vector<int> stripe;           // per curve
  std::size_t size() const { return start.size(); }
};

Segments make_segments(const CurveSet& c, const ThickLineParams& p, double tolerance) {
  Segments g;
  g.total.assign(c.curves(), 0.0);
  g.stripe = curve_stripes(c, p);
  std::vector<std::vector<KeptVertex>> kept(c.curves());
  tbb::parallel_for(std::size_t(0), c.curves(), [&](std::size_t k) {
    const std::size_t b = c.begin(k), e = c.end(k);
    if (e - b < 2) return;
    // Arc length and frame are kept at the kept vertices only: for every point
    // they would be 32 bytes (144 MB for 15,000 lines), written once and read
    // at one point in eight.
    const std::vector<std::uint32_t> keep = douglas_peucker(c.positions, b, e, tolerance);
    const CurveFrames f = rotation_minimizing_frames(c, k);
    std::vector<KeptVertex>& out = kept[k];
    out.reserve(keep.size());
    double s = 0;
    std::size_t i = b;
    for (const std::uint32_t v : keep) {
      for (; i < v; ++i) s += distance(c.positions[i + 1], c.positions[i]);
      out.push_back({v, s, f.u[v - b]});
    }
    g.total[k] = s;  // (the last point is always kept)
  });
  for (std::size_t k = 0; k < c.curves(); ++k) {
    const std::size_t base = g.vertex.size();
    g.vertex.insert(g.vertex.end(), kept[k].begin(), kept[k].end());
    for (std::size_t i = 0; i + 1 < kept[k].size(); ++i) {
      g.start.push_back(std::uint32_t(base + i));
      g.curve.push_back(std::uint32_t(k));
    }
  }
  return g;
}

// Positions in lattice index space: voxel centres at integers.
struct IndexSpace {
  const VoxelLattice& lattice;
  Vec3 operator()(Point3 p) const {
    return (p - lattice.origin) / lattice.voxel;
  }
};

// One segment in voxel units with everything its voxels' tuples are made from,
// in one record: neighbouring voxels mostly share a winner, so pass 2 reads one
// cached record instead of six arrays.
struct Chord {
  Vec3 a, d, dhat;          // start, start to end, unit direction (index space)
  double len2 = 0, len = 0;
  double inv_len2 = 0;      // 1 / len2, 0 for a chord of no length (multiplies: a division per voxel costs more)
  double s0 = 0, s1 = 0, total = 0;  // arc length at both ends, the line's length (world units)
  double speed0 = 0, speed1 = 0;
  Vec3 u0, u1;              // rotation-minimizing U at both ends
  int stripe = 0;
  bool first = false, last = false;  // at the line's start or end (flat caps)
};

// Huge pages: pass 2 reads a voxel's winning chord from anywhere in the array
// (192 bytes a chord, 112 MB for 15,000 lines).
using Chords = std::vector<Chord, LargePageAllocator<Chord>>;

Chords make_chords(const Segments& seg, const CurveSet& c, const IndexSpace& to_index) {
  Chords chords(seg.size());
  tbb::parallel_for(std::size_t(0), chords.size(), [&](std::size_t g) {
    const KeptVertex &kv = seg.vertex[seg.start[g]], &kv1 = seg.vertex[seg.start[g] + 1];
    const std::uint32_t v = kv.index, v1 = kv1.index, k = seg.curve[g];
    Chord& ch = chords[g];
    ch.a = to_index(c.positions[v]);
    ch.d = to_index(c.positions[v1]) - ch.a;
    ch.len2 = dot(ch.d, ch.d), ch.len = std::sqrt(ch.len2);
    ch.inv_len2 = ch.len2 > 0 ? 1 / ch.len2 : 0.0;
    ch.dhat = ch.len > 0 ? ch.d / ch.len : kv.u;
    ch.s0 = kv.s, ch.s1 = kv1.s, ch.total = seg.total[k];
    ch.speed0 = c.speed[v], ch.speed1 = c.speed[v1];
    ch.u0 = kv.u, ch.u1 = kv1.u;
    ch.stripe = seg.stripe[k];
    ch.first = v == c.begin(k), ch.last = v1 + 1 == c.end(k);
  });
  return chords;
}

using FloatLeaf = openvdb::FloatTree::LeafNodeType;
using Vec3Leaf = openvdb::Vec3STree::LeafNodeType;

// One 8^3 block's leaves (null where no voxel of it is active).
struct BlockLeaves {
  FloatLeaf *id = nullptr, *id2 = nullptr, *param = nullptr, *alpha = nullptr, *speed = nullptr;
  Vec3Leaf* normal = nullptr;
};

// Writes one grid's voxels of one block straight into its leaf's buffer and
// mask: setValueOn() tests the buffer for out-of-core data at every voxel (an
// atomic load and a branch), about 5 % of the voxelization's instructions.
template <typename Leaf>
class LeafWriter {
 public:
  using Value = typename Leaf::ValueType;
  LeafWriter(Leaf*& leaf, const openvdb::Coord& origin) : leaf_(leaf), origin_(origin) {}
  void set(openvdb::Index at, const Value& value) {
    if (!values_) {
      if (!leaf_) leaf_ = new Leaf(origin_, openvdb::zeroVal<Value>(), false);
      values_ = leaf_->buffer().data();
    }
    values_[at] = value;
    leaf_->getValueMask().setOn(at);
  }

 private:
  Leaf*& leaf_;
  openvdb::Coord origin_;
  Value* values_ = nullptr;
};

}  // namespace

TraceVolume voxelize_trace_volume(const CurveSet& medial, const ThickLineParams& p, const VoxelLattice& L,
                                  const TraceVolumeGrids& which, const ProgressCallback& progress) {
  if (double(L.count()) > double(1 << 28))
    throw UsageError("trace volume: " + std::to_string(L.nx) + " x " + std::to_string(L.ny) + " x " +
                     std::to_string(L.nz) + " voxels exceed 2^28; use a larger voxel_size");
  if (!(p.radius > 1e-6 * L.voxel)) throw UsageError("trace volume: radius must be more than a millionth of the voxel");
  // Chords within a twentieth of a voxel of the line: far below what the
  // nearest-voxel tuple can show.
  const Segments seg = make_segments(medial, p, 0.05 * L.voxel);
  if (seg.size() >= no_line >> 32) throw UsageError("trace volume: too many segments");
  const IndexSpace to_index{L};
  const Chords chords = make_chords(seg, medial, to_index);
  const double R = p.radius / L.voxel;  // voxel units from here on
  const double reach = R + 0.5, inv_R = 1 / R;
  const int dims[3] = {L.nx, L.ny, L.nz};

  // Pass 1: every voxel centre within reach of a segment keeps the least
  // (distance, segment) key. Each segment visits only the slices across its
  // dominant axis and, in each, the window that its cylinder can reach. The
  // lattice is taken in slabs across z, each filled from the chords that reach it
  // (in their order): one task writes a slab's voxels, so the minimum needs no
  // atomic compare-and-swap, whose waits took about a third of this pass.
  constexpr int slab = 8;
  const int slabs = (dims[2] + slab - 1) / slab;
  std::vector<std::vector<std::uint32_t>> slab_chords(static_cast<std::size_t>(slabs));
  for (std::size_t g = 0; g < chords.size(); ++g) {
    // (A voxel farther than reach across z is never within reach; a voxel more
    // keeps rounding from deciding that.)
    const double z0 = std::min(chords[g].a.z, chords[g].a.z + chords[g].d.z) - reach - 1;
    const double z1 = std::max(chords[g].a.z, chords[g].a.z + chords[g].d.z) + reach + 1;
    const int s0 = std::max(0, ceil_int(z0)) / slab, s1 = std::min(dims[2] - 1, floor_int(z1)) / slab;
    for (int sl = s0; sl <= s1; ++sl) slab_chords[std::size_t(sl)].push_back(std::uint32_t(g));
  }
  // Pass 2 makes a slab's leaves once the slab and a layer on either side of it
  // hold their winners, so the winners live in a ring of four slabs per thread
  // (16 MB at 256^2) instead of a lattice-sized array (134 MB at 256^3, new memory
  // that the 2-core benchmark machine faults in at about 0.5 GB/s). Huge pages: a
  // slab's keys are read and written all over it.
  constexpr int ring_depth = 4 * slab;  // a power of two: a layer's slot is k & (ring_depth - 1)
  using WinnerRing = std::vector<std::uint64_t, LargePageAllocator<std::uint64_t>>;
  tbb::enumerable_thread_specific<WinnerRing> rings;
  const std::size_t layer = std::size_t(dims[0]) * std::size_t(dims[1]);
  // Row j of layer k: the layer lies in slot k mod 32, which no other layer of the
  // three slabs k / slab - 1 ... k / slab + 1 shares.
  auto keys_at = [&](WinnerRing& ring, int j, int k) {
    return ring.data() + std::size_t(k & (ring_depth - 1)) * layer + std::size_t(j) * std::size_t(dims[0]);
  };
  // A lattice less deep than the ring needs only its own depth. No more rings
  // than the lattice's depth holds: they never take more memory than one key a voxel.
  const int ring_layers = std::min(ring_depth, dims[2]);
  const int workers = std::max(1, std::min(tbb::this_task_arena::max_concurrency(), dims[2] / ring_layers));
  // Fills layers z_first..z_last, all in one slab, with their winners.
  auto fill = [&](WinnerRing& ring, int z_first, int z_last) {
    for (int k = z_first; k <= z_last; ++k) std::fill_n(keys_at(ring, 0, k), layer, no_line);
    int first[3] = {0, 0, z_first}, last[3] = {dims[0] - 1, dims[1] - 1, z_last};
    for (const std::uint32_t g : slab_chords[std::size_t(z_first / slab)]) {
      const Chord& ch = chords[g];
      const Vec3 a = ch.a, d = ch.d, b = a + d;
      const double len2 = ch.len2;
      int axis = 0;
      for (int k = 1; k < 3; ++k)
        if (std::fabs(d[k]) > std::fabs(d[axis])) axis = k;
      const int o1 = (axis + 1) % 3, o2 = (axis + 2) % 3;
      // A slice across the dominant axis cuts the cylinder in an ellipse whose
      // extent along each other axis is reach * sqrt(1 + (d_other / d_axis)^2).
      const double r1 = d[axis] != 0 ? d[o1] / d[axis] : 0.0, r2 = d[axis] != 0 ? d[o2] / d[axis] : 0.0;
      const double w1 = reach * std::sqrt(1 + r1 * r1), w2 = reach * std::sqrt(1 + r2 * r2);
      // Where this chord's nearest point to a voxel is an end that it shares with
      // the line's next or previous chord, that chord is at least as near. So an
      // inner chord leaves out the voxels beyond its end (the next chord takes
      // them) and, before its start, keeps only the wedge on the outer side of
      // the bend, where the previous chord's nearest point is that end too (the
      // previous chord leaves it out). Voxels that project onto the chord lie
      // within reach * sin of its ends along the axis (sin: of the angle between
      // chord and axis), and the wedge within reach * (sin + sin(bend) * cos)
      // before its start: about a third fewer voxels to test than with round
      // caps of radius reach at both ends.
      const bool after = ch.last || !(len2 > 0);
      const Vec3* prev = ch.first || !(len2 > 0) || !(chords[g - 1].len2 > 0) ? nullptr : &chords[g - 1].dhat;
      const double c_axis = std::fabs(ch.dhat[axis]), s_axis = std::sqrt(std::max(0.0, 1 - c_axis * c_axis));
      const double side = s_axis * reach + 1e-6;
      double reach_a = reach;
      if (prev) {
        const double cos_bend = dot(*prev, ch.dhat);
        if (cos_bend > 0) reach_a = (s_axis + std::sqrt(std::max(0.0, 1 - cos_bend * cos_bend)) * c_axis) * reach + 1e-6;
      }
      const double reach_b = after ? reach : side;
      const bool a_low = a[axis] <= b[axis];
      const int lo = std::max(first[axis], ceil_int(a_low ? a[axis] - reach_a : b[axis] - reach_b));
      const int hi = std::min(last[axis], floor_int(a_low ? b[axis] + reach_b : a[axis] + reach_a));
      for (int ia = lo; ia <= hi; ++ia) {
        const double t = len2 > 0 && d[axis] != 0 ? std::clamp((ia - a[axis]) / d[axis], 0.0, 1.0) : 0.0;
        const Vec3 c = a + d * t;
        const int j0 = std::max(first[o1], ceil_int(c[o1] - w1)), j1 = std::min(last[o1], floor_int(c[o1] + w1));
        const int k0 = std::max(first[o2], ceil_int(c[o2] - w2)), k1 = std::min(last[o2], floor_int(c[o2] + w2));
        for (int k = k0; k <= k1; ++k)
          for (int j = j0; j <= j1; ++j) {
            int ijk[3];
            ijk[axis] = ia, ijk[o1] = j, ijk[o2] = k;
            const Vec3 x{double(ijk[0]), double(ijk[1]), double(ijk[2])};
            const double tr = dot(x - a, d) * ch.inv_len2;
            if ((tr > 1 && !after) || (tr < 0 && prev && dot(x - a, *prev) < -1e-9)) continue;
            const double tc = std::clamp(tr, 0.0, 1.0);
            const Vec3 off = x - (a + d * tc);
            const double dist2 = dot(off, off);
            if (!(dist2 < reach * reach)) continue;
            const std::uint64_t key =
                (std::uint64_t(std::bit_cast<std::uint32_t>(float(std::sqrt(dist2)))) << 32) | std::uint64_t(g);
            std::uint64_t& slot = keys_at(ring, ijk[1], ijk[2])[ijk[0]];
            slot = std::min(slot, key);
          }
      }
    }
  };

  // Pass 2: each 8^3 block of voxels becomes leaves of the grids, from its
  // winners' closest points.
  constexpr int B = slab;
  const int bx = (L.nx + B - 1) / B, by = (L.ny + B - 1) / B, bz = slabs;
  std::vector<BlockLeaves> blocks(std::size_t(bx) * by * bz);
  const Vec3 light = normalize(p.light);
  auto make_leaves = [&](WinnerRing& ring, int kb) {
    // Block columns of this slab with a winner in them or in the layer above or
    // below: only the empty voxels of their blocks and their neighbours' can be
    // in the shell.
    std::vector<unsigned char> has_winner(std::size_t(bx) * by, 0), near_winner(std::size_t(bx) * by, 0);
    for (int k = std::max(kb * B - 1, 0); k <= std::min(kb * B + B, L.nz - 1); ++k)
      for (int j = 0; j < L.ny; ++j) {
        const std::uint64_t* keys = keys_at(ring, j, k);
        for (int ib = 0; ib < bx; ++ib) {
          unsigned char& has = has_winner[std::size_t(ib) + std::size_t(bx) * std::size_t(j / B)];
          for (int i = ib * B; i < std::min(L.nx, ib * B + B) && !has; ++i) has = keys[i] != no_line;
        }
      }
    for (int jb = 0; jb < by; ++jb)
      for (int ib = 0; ib < bx; ++ib) {
        bool any = false;
        for (int b = std::max(jb - 1, 0); b <= std::min(jb + 1, by - 1); ++b)
          for (int a = std::max(ib - 1, 0); a <= std::min(ib + 1, bx - 1); ++a)
            any |= has_winner[std::size_t(a) + std::size_t(bx) * std::size_t(b)] != 0;
        near_winner[std::size_t(ib) + std::size_t(bx) * std::size_t(jb)] = any;
      }
    auto row_of_blocks = [&](int jb) {
      for (int ib = 0; ib < bx; ++ib) {
        BlockLeaves& leaves = blocks[std::size_t(ib) + std::size_t(bx) * (jb + std::size_t(by) * kb)];
        const openvdb::Coord origin(ib * B, jb * B, kb * B);
        const bool near = near_winner[std::size_t(ib) + std::size_t(bx) * std::size_t(jb)] != 0;
        LeafWriter<FloatLeaf> id_out(leaves.id, origin), id2_out(leaves.id2, origin), param_out(leaves.param, origin),
            alpha_out(leaves.alpha, origin), speed_out(leaves.speed, origin);
        LeafWriter<Vec3Leaf> normal_out(leaves.normal, origin);
        // A row of the block at a time, in phases: each phase's loop holds one
        // step of every voxel's tuple, whose long chains of divisions and square
        // roots then overlap from voxel to voxel (the arithmetic per voxel is
        // unchanged).
        struct Voxel {
          const Chord* ch;
          int i;
          bool shell;
          double t, r, s, cap;
          Vec3 off, u;
          double fa, fb;
        };
        Voxel row[B];
        for (int k = kb * B; k < std::min(L.nz, kb * B + B); ++k)
          for (int j = jb * B; j < std::min(L.ny, jb * B + B); ++j) {
            int n = 0;
            const std::uint64_t* keys = keys_at(ring, j, k);
            for (int i = ib * B; i < std::min(L.nx, ib * B + B); ++i) {
              std::uint64_t key = keys[i];
              // A voxel next to a covered one holds the tuple of its neighbours'
              // nearest line (alpha stays 0): a sample whose nearest voxel lies just
              // outside a line still finds that line's tuple, in every renderer.
              const bool shell = key == no_line;
              if (shell) {
                if (!near) continue;
                // (The neighbourhood clipped to the lattice once, not per neighbour.)
                const int i0 = std::max(i - 1, 0), i1 = std::min(i + 1, L.nx - 1);
                for (int nk = std::max(k - 1, 0); nk <= std::min(k + 1, L.nz - 1); ++nk)
                  for (int nj = std::max(j - 1, 0); nj <= std::min(j + 1, L.ny - 1); ++nj) {
                    const std::uint64_t* row_keys = keys_at(ring, nj, nk);
                    for (int ni = i0; ni <= i1; ++ni) key = std::min(key, row_keys[ni]);
                  }
                if (key == no_line) continue;
              }
              Voxel& v = row[n++];
              v.ch = &chords[std::size_t(key & 0xffffffffULL)], v.i = i, v.shell = shell;
            }
            // Where along the chord, and how far from it.
            for (int m = 0; m < n; ++m) {
              Voxel& v = row[m];
              const Chord& ch = *v.ch;
              const Vec3 x{double(v.i), double(j), double(k)};
              const double len = ch.len;
              const double tr = dot(x - ch.a, ch.d) * ch.inv_len2;
              v.t = std::clamp(tr, 0.0, 1.0);
              v.off = x - (ch.a + ch.d * v.t);
              // A line's ends are flat: beyond its first or last point the distance
              // across is measured from the axis, and the coverage ramps from 1 half
              // a voxel inside the end plane to 0 half a voxel outside it.
              v.cap = 1;
              if (ch.first) v.cap = std::min(v.cap, std::clamp(0.5 + tr * len, 0.0, 1.0));
              if (ch.last) v.cap = std::min(v.cap, std::clamp(0.5 + (1 - tr) * len, 0.0, 1.0));
              if ((ch.first && tr < 0) || (ch.last && tr > 1)) v.off = v.off - ch.dhat * dot(v.off, ch.dhat);
              v.r = length(v.off);
              v.s = ch.s0 + v.t * (ch.s1 - ch.s0);
            }
            // Across the line in its rotation-minimizing frame: fractions of R.
            for (int m = 0; m < n; ++m) {
              Voxel& v = row[m];
              const Chord& ch = *v.ch;
              const Vec3& dhat = ch.dhat;
              Vec3 u = ch.u0 * (1 - v.t) + ch.u1 * v.t;
              u = u - dhat * dot(u, dhat);
              const double u_len = length(u);
              v.u = u_len > 1e-12 ? u * (1 / u_len) : ch.u0;  // normalize(u), its length taken once
              const Vec3 w = cross(dhat, v.u);
              v.fa = dot(v.off, v.u) * inv_R, v.fb = dot(v.off, w) * inv_R;
              const double m2 = v.fa * v.fa + v.fb * v.fb;
              if (m2 > 1) {  // (within the disc sqrt(m2) <= 1 too: no root needed there)
                const double mag = std::sqrt(m2);
                if (mag > 1) v.fa /= mag, v.fb /= mag;
              }
            }
            for (int m = 0; m < n; ++m) {
              const Voxel& v = row[m];
              const Chord& ch = *v.ch;
              const double coverage = std::clamp(R - v.r + 0.5, 0.0, 1.0) * v.cap;
              const double ar = p.edge > 0 ? radial_alpha(v.r * L.voxel, p.radius, p.edge) : 1.0;
              const float alpha = v.shell ? 0.0f : float(coverage * ar * along_alpha(v.s, ch.total, p.end_fade));
              const openvdb::Index at = FloatLeaf::coordToOffset(openvdb::Coord(v.i, j, k));
              id_out.set(at, float(trace_id_of(ch.stripe, v.fa, p)));
              if (which.trace_id2) id2_out.set(at, float(trace_id2_of(v.fb)));
              param_out.set(at, float(trace_param_of(v.s, p.segment_length)));
              if (alpha > 0) alpha_out.set(at, alpha);
              if (which.speed) speed_out.set(at, float(ch.speed0 * (1 - v.t) + ch.speed1 * v.t));
              if (which.normal) {
                const Vec3 nv = p.normal == NormalMode::light_tangent || !(v.r > 1e-6)
                                    ? light_tangent_normal(light, ch.dhat, v.u)
                                    : v.off / v.r;
                normal_out.set(at, openvdb::Vec3s(float(nv.x), float(nv.y), float(nv.z)));
              }
            }
          }
      }
    };
    // Block rows as tasks: a thread with no run of its own (a lattice too shallow
    // for a ring per thread, or the last runs) makes them. Isolated: a thread
    // waiting here must not start a task that would take this thread's ring.
    tbb::this_task_arena::isolate([&] { tbb::parallel_for(0, by, row_of_blocks); });
  };

  // Tasks take runs of slabs in order: each fills the layer below its run's first
  // slab, then each slab and the next one's first layer (or the whole next slab,
  // when it takes that slab too) before making that slab's leaves. A run ends at
  // a slab another task has taken; the task then starts a run in the middle of
  // the longest stretch of slabs nobody has taken (at its start, when that is the
  // lattice's first slab). So the load stays balanced with few extra layers to
  // fill. The winners, and so every leaf, do not depend on how the slabs fall.
  std::mutex claim_mutex;
  std::vector<unsigned char> taken(static_cast<std::size_t>(slabs), 0);
  int slabs_done = 0;
  auto take_next = [&](int s) {  // the next slab of a run, if nobody has taken it
    std::lock_guard lock(claim_mutex);
    if (s >= slabs || taken[std::size_t(s)]) return false;
    return taken[std::size_t(s)] = 1, true;
  };
  auto start_run = [&] {  // a new run's first slab, or -1 when every slab is taken
    std::lock_guard lock(claim_mutex);
    int best = -1, best_length = 0;
    for (int s = 0; s < slabs;) {
      if (taken[std::size_t(s)]) {
        ++s;
        continue;
      }
      int e = s;
      while (e < slabs && !taken[std::size_t(e)]) ++e;
      if (e - s > best_length) best = s, best_length = e - s;
      s = e;
    }
    if (best < 0) return -1;
    const int s = best == 0 ? 0 : best + best_length / 2;
    taken[std::size_t(s)] = 1;
    return s;
  };
  auto slab_last = [&](int s) { return std::min(dims[2], s * slab + slab) - 1; };
  tbb::parallel_for(0, workers, [&](int) {
    for (int s = start_run(); s >= 0; s = start_run()) {
      WinnerRing& ring = rings.local();
      if (ring.empty()) ring.resize(std::size_t(ring_layers) * layer);
      if (s > 0) fill(ring, s * slab - 1, s * slab - 1);
      fill(ring, s * slab, slab_last(s));
      for (bool more = true; more; ++s) {
        more = take_next(s + 1);
        if (s + 1 < slabs) fill(ring, (s + 1) * slab, more ? slab_last(s + 1) : (s + 1) * slab);
        make_leaves(ring, s);
        if (progress) {  // under the lock, so fractions arrive in order
          std::lock_guard lock(claim_mutex);
          progress("trace volume", double(++slabs_done) / slabs);
        }
      }
    }
  });

  TraceVolume out;
  out.voxel = L.voxel;
  out.segments = (long long)seg.size();
  for (double sp : medial.speed) out.max_speed = std::max(out.max_speed, sp);
  auto make = [&](const char* name) {
    auto grid = openvdb::FloatGrid::create(0.0f);
    grid->setName(name);
    grid->setTransform(L.transform());
    return grid;
  };
  out.trace_id = make("trace_id"), out.trace_param = make("trace_param"), out.alpha = make("alpha");
  out.alpha->setGridClass(openvdb::GRID_FOG_VOLUME);
  if (which.trace_id2) out.trace_id2 = make("trace_id2");
  if (which.speed) out.speed = make("speed");
  if (which.normal) {
    out.normal = openvdb::Vec3SGrid::create(openvdb::Vec3s(0.0f));
    out.normal->setName("normal");
    out.normal->setTransform(L.transform());
    out.normal->setVectorType(openvdb::VEC_COVARIANT_NORMALIZE);
  }
  for (BlockLeaves& b : blocks) {  // a fixed order: the same trees for any thread count
    if (b.alpha) out.active_voxels += (long long)b.alpha->onVoxelCount();
    if (b.id) out.trace_id->tree().addLeaf(b.id);
    if (b.id2) out.trace_id2->tree().addLeaf(b.id2);
    if (b.param) out.trace_param->tree().addLeaf(b.param);
    if (b.alpha) out.alpha->tree().addLeaf(b.alpha);
    if (b.speed) out.speed->tree().addLeaf(b.speed);
    if (b.normal) out.normal->tree().addLeaf(b.normal);
  }
  return out;
}

TupleAtlas make_tuple_atlas(const TraceVolume& tv) {
  TupleAtlas a;
  openvdb::CoordBBox box = tv.trace_id->evalActiveVoxelBoundingBox();  // the lines and their shell
  if (box.empty()) box = openvdb::CoordBBox(openvdb::Coord(0), openvdb::Coord(0));
  box.expand(1);
  const openvdb::Coord dim = box.dim();
  a.nx = dim.x(), a.ny = dim.y(), a.nz = dim.z();
  // Near-square images: columns x rows tiles with columns * nx close to rows * ny.
  a.columns = std::max(1, int(std::ceil(std::sqrt(double(a.nz) * a.ny / a.nx))));
  a.rows = (a.nz + a.columns - 1) / a.columns;
  if (double(a.width()) * a.height() > double(1 << 28)) throw UsageError("trace volume: too large for a tuple atlas");
  const openvdb::Vec3d o = tv.alpha->indexToWorld(box.min().asVec3d());
  a.origin = {o.x(), o.y(), o.z()};
  a.voxel = tv.voxel;
  const std::size_t texels = std::size_t(a.width()) * std::size_t(a.height());
  a.tuples.assign(4 * texels, 0.0f);
  if (tv.normal) a.normals.assign(3 * texels, 0.0f);
  const float inv_speed = tv.max_speed > 0 ? float(1.0 / tv.max_speed) : 0.0f;
  tbb::parallel_for(0, a.nz, [&](int k) {
    auto id = tv.trace_id->getConstAccessor(), param = tv.trace_param->getConstAccessor();
    std::optional<openvdb::FloatGrid::ConstAccessor> id2, speed;
    std::optional<openvdb::Vec3SGrid::ConstAccessor> normal;
    if (tv.trace_id2) id2.emplace(tv.trace_id2->getConstAccessor());
    if (tv.speed) speed.emplace(tv.speed->getConstAccessor());
    if (tv.normal) normal.emplace(tv.normal->getConstAccessor());
    const int x0 = (k % a.columns) * a.nx, y0 = (k / a.columns) * a.ny;
    for (int j = 0; j < a.ny; ++j)
      for (int i = 0; i < a.nx; ++i) {
        const openvdb::Coord c = box.min() + openvdb::Coord(i, j, k);
        const std::size_t t = std::size_t(y0 + j) * std::size_t(a.width()) + std::size_t(x0 + i);
        a.tuples[4 * t] = id.getValue(c);
        a.tuples[4 * t + 1] = param.getValue(c);
        a.tuples[4 * t + 2] = id2 ? id2->getValue(c) : 0.5f;
        a.tuples[4 * t + 3] = speed ? speed->getValue(c) * inv_speed : 0.0f;
        if (normal) {
          const openvdb::Vec3s n = normal->getValue(c);
          for (int m = 0; m < 3; ++m) a.normals[3 * t + std::size_t(m)] = n[m];
        }
      }
  });
  return a;
}

}  // namespace flowscene

// A curvilinear (structured, warped) grid of one or more blocks: CFD output whose
// cells are distorted hexahedra (seed 002, Uselton 1991: "each cell can be thought
// of as a distorted cube"), with cell sizes that may differ by orders of magnitude.
//
// Each block stores its node positions explicitly, i fastest. Inside a cell the
// field is the trilinear interpolant in the cell's parametric coordinates (r, s, t)
// in [0, 1]^3, the same map that places the cell in space; locating a point means
// inverting that map:
//   - a bounding-volume hierarchy over the cells' boxes finds candidate cells for a
//     first point (seed 002 finds the first cell with an item buffer; a BVH answers
//     the same question for points as well as rays);
//   - Newton's method with a backtracking line search inverts the trilinear map in
//     a candidate, from the cell centre, with bounded iterations;
//   - along a streamline the next point is searched from the previous cell by
//     walking to the neighbour the parametric coordinates point to (CellCursor).
// IBLANK resolves overlapping blocks: cells with a hole node (iblank 0) are never
// used, and a cell whose nodes are all field points (1) wins over one with fringe
// nodes (< 0, interpolated from another block).
#pragma once

#include "field/field.h"
#include "field/uniform_grid.h"

#include <array>
#include <cstdint>
#include <optional>
#include <string>
#include <vector>

namespace flowscene {

struct CurvilinearBlock {
  GridDims dims;                              // nodes along i, j, k (each >= 2)
  std::vector<double> xyz;                    // 3 per node, node (i,j,k) at i + ni*(j + nj*k)
  std::vector<float> vectors;                 // 3 per node
  std::vector<int> iblank;                    // empty: all field points; else one per node
  std::vector<std::vector<float>> scalars;    // one array per CurvilinearGrid::scalar_names()

  std::size_t index(int i, int j, int k) const {
    return std::size_t(i) + std::size_t(dims.nx) * (std::size_t(j) + std::size_t(dims.ny) * std::size_t(k));
  }
  Point3 node(std::size_t n) const { return {xyz[3 * n], xyz[3 * n + 1], xyz[3 * n + 2]}; }
};

// Where a point lies: block, cell (i, j, k) and parametric coordinates in the cell.
struct CellLocation {
  int block = -1;  // -1: not located
  int i = 0, j = 0, k = 0;
  double r = 0.5, s = 0.5, t = 0.5;
};

class CurvilinearGrid final : public Field {
 public:
  // Throws UsageError for a block with fewer than 2 nodes on an axis, arrays of the
  // wrong size, non-finite coordinates, or scalars that do not match scalar_names.
  // free_stream: the solution's free-stream velocity when the file states it.
  CurvilinearGrid(std::vector<CurvilinearBlock> blocks, std::vector<std::string> scalar_names = {},
                  std::optional<Vec3> free_stream = std::nullopt);

  Sample sample(Point3 p) const override;
  Bounds3 bounds() const override { return bounds_; }
  // The shortest edge of the cell holding p (the grid's shortest edge outside).
  double cell_size(Point3 p) const override;
  // The bounding box of the cell holding p.
  Bounds3 cell_at(Point3 p, Vec3 dir) const override;
  GridKind kind() const override { return GridKind::curvilinear; }
  std::string describe() const override;
  const std::vector<std::string>& scalar_names() const override { return scalar_names_; }
  std::optional<double> sample_scalar(int index, Point3 p) const override;
  std::optional<Vec3> free_stream() const override { return free_stream_; }

  // Locates p starting from `hint` (a previous answer, or block -1 for none): a
  // short walk through neighbouring cells, then the hierarchy. On success hint
  // holds the answer; on failure hint.block is -1.
  bool locate(Point3 p, CellLocation& hint) const;
  // The shortest edge and the bounding box of a located cell (block -1: the grid's
  // shortest edge, a cube of it around p).
  double cell_size(const CellLocation& loc) const;
  Bounds3 cell_box(const CellLocation& loc, Point3 p) const;
  // The interpolated vector (or scalar array `index`) at a location.
  Sample vector_at(const CellLocation& loc) const;
  double scalar_at(int index, const CellLocation& loc) const;
  // The position of parametric point (r, s, t) of a cell: the trilinear map itself.
  Point3 position(int block, int i, int j, int k, double r, double s, double t) const;
  // Newton inversion of that map in one cell; true when p lies in the cell (r, s, t
  // within [0, 1] up to 1e-9). On false (r, s, t) is the last iterate, clamped to
  // [-1, 2]^3, pointing at the neighbour to try. from_guess: start from the given
  // (r, s, t) instead of the cell centre.
  bool cell_coordinates(int block, int i, int j, int k, Point3 p, double& r, double& s, double& t,
                        bool from_guess = false) const;
  // 0: a hole (some node has iblank 0), 1: fringe (some node < 0), 2: field cell.
  std::uint8_t cell_class(int block, int i, int j, int k) const;
  // The eight corners, bit 0 of the index stepping i, bit 1 j, bit 2 k.
  std::array<Point3, 8> corners(int block, int i, int j, int k) const;

  // Cell faces: 0 and 1 face -i and +i, 2 and 3 -j and +j, 4 and 5 -k and +k. Each
  // is the bilinear patch the trilinear map gives it, intersected exactly, so the
  // two cells sharing a face see the same surface and a ray or a step never slips
  // through a crack between them.
  // Face f's corners in cyclic order (corner bits: 1 = i+1, 2 = j+1, 4 = k+1).
  static constexpr int face_corners[6][4] = {{0, 2, 6, 4}, {1, 3, 7, 5}, {0, 1, 5, 4},
                                             {2, 3, 7, 6}, {0, 1, 3, 2}, {4, 5, 7, 6}};
  // The ray parameters (up to 2) at which o + t d crosses face f; returns the count.
  int face_hits(int block, int i, int j, int k, int face, Point3 o, Vec3 d, double t[2]) const;
  // The nearest crossing beyond t_min of any face other than skip_face (-1: none
  // skipped), with its face in exit_face; +inf and exit_face -1 when there is none.
  double cell_exit(int block, int i, int j, int k, Point3 o, Vec3 d, double t_min, int skip_face, int& exit_face) const;
  // How far p (located in loc) travels along unit u to the next face ahead. A point
  // on the face it leaves by continues in the neighbour across it (loc moves
  // there); +inf when that face is the block's boundary.
  double distance_to_face(CellLocation& loc, Point3 p, Vec3 u) const;

  const std::vector<CurvilinearBlock>& blocks() const { return blocks_; }
  std::size_t cell_count() const;
  // Ratio of the longest to the shortest cell edge over the grid.
  double edge_ratio() const { return max_edge_ / min_edge_; }

 private:
  struct CellRef {
    std::uint32_t block, i, j, k;
  };
  struct Node {
    Bounds3 box;
    std::uint32_t first = 0, count = 0;  // leaf: cells [first, first + count); inner: count 0, children first, first+1
  };

  bool search(Point3 p, CellLocation& out) const;  // the hierarchy
  void build_hierarchy();

  std::vector<CurvilinearBlock> blocks_;
  std::vector<std::vector<std::uint8_t>> classes_;  // per block, per cell
  std::vector<std::string> scalar_names_;
  std::optional<Vec3> free_stream_;
  Bounds3 bounds_;
  double min_edge_ = 0, max_edge_ = 0;
  std::vector<CellRef> cells_;  // in hierarchy order
  std::vector<Bounds3> cell_boxes_;
  std::vector<Node> nodes_;
};

// The field a streamline tracer samples: a grid plus the cell of the previous
// sample, so consecutive points are found by walking rather than searching. One
// cursor per curve keeps tracing deterministic for any thread count.
class CurvilinearCursor {
 public:
  explicit CurvilinearCursor(const CurvilinearGrid& grid) : grid_(grid) {}
  Sample sample(Point3 p) const {
    if (!grid_.locate(p, last_)) return {{}, SampleStatus::outside};
    return grid_.vector_at(last_);
  }
  Bounds3 bounds() const { return grid_.bounds(); }
  // Found by the same walk as the samples, not a search from the hierarchy.
  double cell_size(Point3 p) const {
    grid_.locate(p, last_);
    return grid_.cell_size(last_);
  }
  Bounds3 cell_at(Point3 p, Vec3 /*dir*/) const {
    grid_.locate(p, last_);
    return grid_.cell_box(last_, p);
  }
  GridKind kind() const { return GridKind::curvilinear; }
  // Cell-face stepping (seed 000) on warped cells: how far p travels along unit u to
  // the next face of its hexahedron; nullopt outside, +inf when no face lies ahead
  // (p on the face it is leaving by).
  std::optional<double> distance_to_cell_face(Point3 p, Vec3 u) const {
    if (!grid_.locate(p, last_)) return std::nullopt;
    return grid_.distance_to_face(last_, p, u);
  }

 private:
  const CurvilinearGrid& grid_;
  mutable CellLocation last_;
};

}  // namespace flowscene

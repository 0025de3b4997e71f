// The Field interface: a 3D vector field that can be sampled anywhere in world space.
//
// Every consumer (integrators, voxelizers, derived quantities) sees a field only
// through this interface, so uniform, rectilinear, curvilinear and analytic fields
// are interchangeable. sample() never throws: it reports where the answer is not
// a valid vector through SampleStatus, which the hot loops turn into a
// termination reason.
#pragma once

#include "util/vec3.h"

#include <cmath>
#include <optional>
#include <string>
#include <vector>

namespace flowscene {

enum class SampleStatus {
  ok,
  outside,  // the point lies outside the field's domain
  invalid,  // the interpolated vector has a NaN or Inf component
};

struct Sample {
  Vec3 v;
  SampleStatus status = SampleStatus::ok;
};

enum class GridKind { uniform, rectilinear, curvilinear, analytic };

class Field {
 public:
  virtual ~Field() = default;

  // The interpolated vector at p (world units).
  virtual Sample sample(Point3 p) const = 0;

  // The world-space box holding the domain.
  virtual Bounds3 bounds() const = 0;

  // A local cell size at p in world units: the natural length for steps given in
  // cell units. For a uniform grid it is the smallest spacing.
  virtual double cell_size(Point3 p) const = 0;

  // The grid cell holding p, as a world box; a point on a face belongs to the cell
  // that `dir` points into. Cell-face stepping (seed 000) walks these. Fields
  // without cells answer with a cube of cell_size(p) on a lattice from bounds().min.
  virtual Bounds3 cell_at(Point3 p, Vec3 dir) const;

  virtual GridKind kind() const = 0;

  // One line for `flowscene info` and reports, e.g. "uniform 96x96x96 over [0,1]^3".
  virtual std::string describe() const = 0;

  // Named scalars the field carries besides its vectors (a PLOT3D solution's
  // density, pressure, Mach number), interpolated like the vectors; nullopt where
  // p is outside or the value is not finite.
  virtual const std::vector<std::string>& scalar_names() const {
    static const std::vector<std::string> none;
    return none;
  }
  virtual std::optional<double> sample_scalar(int /*index*/, Point3 /*p*/) const { return std::nullopt; }

  // The free-stream velocity when the data states it (a PLOT3D header's Mach number
  // and angle of attack); nullopt lets estimate_free_stream() measure it.
  virtual std::optional<Vec3> free_stream() const { return std::nullopt; }
};

inline Bounds3 Field::cell_at(Point3 p, Vec3 dir) const {
  const double h = cell_size(p);
  const Point3 o = bounds().min;
  Point3 lo, hi;
  double l[3], u[3];
  for (int a = 0; a < 3; ++a) {
    double t = (p[a] - o[a]) / h;
    double i = std::floor(t);
    if (t == i && dir[a] < 0) i -= 1;  // on a face, moving down: the lower cell
    l[a] = o[a] + i * h;
    u[a] = l[a] + h;
  }
  lo = {l[0], l[1], l[2]};
  hi = {u[0], u[1], u[2]};
  return {lo, hi};
}

}  // namespace flowscene

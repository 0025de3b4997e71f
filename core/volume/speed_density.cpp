#include "volume/speed_density.h"

#include "util/errors.h"

#include <tbb/parallel_for.h>

#include <algorithm>
#include <cmath>
#include <vector>

namespace flowscene {

openvdb::FloatGrid::Ptr make_speed_density(const Field& field, const SpeedDensityParams& params) {
  openvdb::initialize();
  const Bounds3 b = field.bounds();
  const double h = params.voxel_size;
  const Vec3 e = b.extent();
  const int nx = std::max(1, int(std::floor(e.x / h))), ny = std::max(1, int(std::floor(e.y / h))),
            nz = std::max(1, int(std::floor(e.z / h)));
  if (double(nx) * ny * nz > 1024.0 * 1024.0 * 1024.0)
    throw UsageError("density volume: voxel_size " + std::to_string(h) + " gives more than 1024^3 voxels");

  // Dense speed samples first (parallel over z-slices, each voxel written once), then
  // the sparse grid in a fixed order: the result does not depend on thread count.
  std::vector<float> speed(std::size_t(nx) * ny * nz);
  auto centre = [&](int i, int j, int k) {
    return b.min + Vec3{(i + 0.5) * h, (j + 0.5) * h, (k + 0.5) * h};
  };
  tbb::parallel_for(0, nz, [&](int k) {
    for (int j = 0; j < ny; ++j)
      for (int i = 0; i < nx; ++i) {
        Sample s = field.sample(centre(i, j, k));
        speed[std::size_t(i) + std::size_t(nx) * (j + std::size_t(ny) * k)] =
            s.status == SampleStatus::ok ? float(length(s.v)) : 0.0f;
      }
  });
  float max_speed = 0;
  for (float s : speed) max_speed = std::max(max_speed, s);

  auto grid = openvdb::FloatGrid::create(0.0f);
  grid->setName("density");
  grid->setGridClass(openvdb::GRID_FOG_VOLUME);
  auto xform = openvdb::math::Transform::createLinearTransform(h);
  xform->postTranslate(openvdb::Vec3d(b.min.x + 0.5 * h, b.min.y + 0.5 * h, b.min.z + 0.5 * h));
  grid->setTransform(xform);
  if (max_speed <= 0) return grid;

  auto acc = grid->getAccessor();
  const double low = params.low;
  for (int k = 0; k < nz; ++k)
    for (int j = 0; j < ny; ++j)
      for (int i = 0; i < nx; ++i) {
        double u = speed[std::size_t(i) + std::size_t(nx) * (j + std::size_t(ny) * k)] / max_speed;
        double d = std::clamp((u - low) / (1.0 - low), 0.0, 1.0);
        if (d > 0) acc.setValue(openvdb::Coord(i, j, k), float(d));
      }
  return grid;
}

}  // namespace flowscene

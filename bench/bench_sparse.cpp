// Sparse volumes against dense: the tornado's speed density at 128^3 voxels,
// written as the exporter writes it, beside the same lattice stored dense (every
// voxel active in a .vdb, and raw float32). Args: low in percent (30: the look's
// default, 45: the demo's), and 1 to store floats as half. The field-volumes
// issue's target: sparse under 30% of dense.
#include "field/builtin_fields.h"
#include "io/vdb_writer.h"
#include "volume/speed_density.h"
#include "volume/voxel_lattice.h"

#include <benchmark/benchmark.h>

#include <filesystem>
#include <unistd.h>

namespace flowscene {
namespace {

void BM_SparseTornadoDensity(benchmark::State& state) {
  const UniformGrid field = make_builtin_field("tornado", {{"res", "128"}});
  const auto dir = std::filesystem::temp_directory_path() / ("flowscene_sparse_" + std::to_string(::getpid()));
  std::filesystem::create_directories(dir);
  openvdb::FloatGrid::Ptr sparse;
  for (auto _ : state) sparse = make_speed_density(field, {1.0 / 128, state.range(0) / 100.0});
  sparse->setSaveFloatAsHalf(state.range(1) != 0);
  write_vdb(dir / "sparse.vdb", {sparse});
  // The same values with every lattice voxel active (a dense grid).
  const VoxelLattice lattice = VoxelLattice::covering(field.bounds(), 1.0 / 128, "dense", 0);
  auto dense = openvdb::FloatGrid::create(0.0f);
  dense->setTransform(lattice.transform());
  dense->setName("density");
  auto in = sparse->getConstAccessor();
  auto out = dense->getAccessor();
  for (int k = 0; k < lattice.nz; ++k)
    for (int j = 0; j < lattice.ny; ++j)
      for (int i = 0; i < lattice.nx; ++i) out.setValueOn(openvdb::Coord(i, j, k), in.getValue(openvdb::Coord(i, j, k)));
  write_vdb(dir / "dense.vdb", {dense});
  const double sparse_bytes = double(std::filesystem::file_size(dir / "sparse.vdb"));
  const double dense_bytes = double(std::filesystem::file_size(dir / "dense.vdb"));
  state.counters["active_fraction"] = double(sparse->activeVoxelCount()) / double(lattice.count());
  state.counters["sparse_MB"] = sparse_bytes / 1e6;
  state.counters["dense_vdb_MB"] = dense_bytes / 1e6;
  state.counters["dense_raw_MB"] = 4.0 * double(lattice.count()) / 1e6;
  state.counters["sparse_over_dense_vdb"] = sparse_bytes / dense_bytes;
  state.counters["sparse_over_dense_raw"] = sparse_bytes / (4.0 * double(lattice.count()));
  std::filesystem::remove_all(dir);
}
BENCHMARK(BM_SparseTornadoDensity)
    ->Args({30, 0})
    ->Args({45, 0})
    ->Args({30, 1})
    ->Unit(benchmark::kMillisecond)
    ->UseRealTime()
    ->Iterations(3);

}  // namespace
}  // namespace flowscene

// OpenVDB files (.vdb): the first Vec3SGrid (or the one option grid=NAME names)
// becomes a UniformGrid over the grid's active voxel bounding box, node (i, j, k) at
// indexToWorld(bbox.min + (i, j, k)). Inactive voxels inside the box take the grid's
// background value, whatever an inactive voxel happens to store.
//
// The transform must map index axes onto world axes with a positive scale per axis
// (UniformScale/Scale maps with or without translation); rotated, sheared or
// frustum transforms are rejected, because a UniformGrid cannot hold them.
#include "io/field_readers.h"

#include "io/reader_support.h"
#include "io/vdb_file.h"

#include "util/errors.h"

#include <openvdb/io/File.h>
#include <openvdb/openvdb.h>

#include <iostream>
#include <new>
#include <sstream>

namespace flowscene::io {

namespace {

// OpenVDB prints some warnings about damaged files to std::cerr; errors here are one
// line, so its output is held back while it reads and added to our message.
class HoldBackCerr {
 public:
  HoldBackCerr() : saved_(std::cerr.rdbuf(held_.rdbuf())) {}
  ~HoldBackCerr() { std::cerr.rdbuf(saved_); }
  HoldBackCerr(const HoldBackCerr&) = delete;
  HoldBackCerr& operator=(const HoldBackCerr&) = delete;
  // The first line OpenVDB printed, as " (OpenVDB: ...)", or "".
  std::string note() const {
    std::string text = held_.str();
    text = text.substr(0, text.find('\n'));
    return text.empty() ? "" : " (OpenVDB: " + openvdb_text(text) + ")";
  }

 private:
  std::ostringstream held_;
  std::streambuf* saved_;
};

openvdb::Vec3SGrid::Ptr read_vector_grid(const std::string& path, const std::string& wanted,
                                         std::vector<std::string>& rows) {
  openvdb::io::File file(path);
  file.open(/*delayLoad=*/false);  // the grids' metadata; no memory map, no delayed-load masks
  openvdb::GridPtrVecPtr metas = file.readAllGridMetadata();
  std::string chosen, names;
  bool found = false;  // grid names may be empty
  for (const auto& meta : *metas) {
    const std::string type = meta->type();
    rows.push_back((meta->getName().empty() ? "(unnamed)" : meta->getName()) + ": " + meta->valueType() + " grid");
    names += (names.empty() ? "" : ", ") + meta->getName() + " (" + type + ")";
    const bool vec3s = type == openvdb::Vec3SGrid::gridType();
    if (found) continue;
    if (wanted.empty() ? vec3s : meta->getName() == wanted) {
      if (!vec3s)
        throw InputError(path, "grid '" + wanted + "'", "is a " + type + ", not a Vec3SGrid of vectors");
      chosen = meta->getName();
      found = true;
      rows.back() += " (read)";
    }
  }
  if (!found) {
    if (!wanted.empty())
      throw UsageError(path + ": grid=" + wanted + ": no grid of that name (found: " + (names.empty() ? "none" : names) +
                       ")");
    throw InputError(path, "", "no Vec3SGrid in the file (found: " + (names.empty() ? "no grids" : names) + ")");
  }
  if (chosen.empty()) return openvdb::gridPtrCast<openvdb::Vec3SGrid>(file.readGrid(chosen));  // an unnamed grid
  file.close();
  // The values through read_grids_in_parallel's buffered stream: io::File made an
  // lseek per leaf (65,575 for a 256^3 field). read_vdb_field checked the file.
  return openvdb::gridPtrCast<openvdb::Vec3SGrid>(read_checked_grids_in_parallel(path, {chosen})[0]);
}

// The grid's values over `box` (d nodes), x fastest: the background, then every
// active voxel and the active part of every active tile.
VectorValues dense_values(const openvdb::Vec3SGrid& grid, const openvdb::CoordBBox& box, const GridDims& d) {
  const openvdb::Coord lo = box.min();
  const openvdb::Vec3f background = grid.background();
  VectorValues values;
  values.f.resize(3 * d.count());
  for (std::size_t n = 0; n < d.count(); ++n) {
    values.f[3 * n] = background.x();
    values.f[3 * n + 1] = background.y();
    values.f[3 * n + 2] = background.z();
  }
  auto put = [&](const openvdb::Coord& c, const openvdb::Vec3f& v) {
    const std::size_t n = std::size_t(c.x() - lo.x()) +
                          std::size_t(d.nx) * (std::size_t(c.y() - lo.y()) + std::size_t(d.ny) * std::size_t(c.z() - lo.z()));
    values.f[3 * n] = v.x();
    values.f[3 * n + 1] = v.y();
    values.f[3 * n + 2] = v.z();
  };
  // Active values: single voxels, and tiles that stand for whole blocks of them.
  for (auto v = grid.cbeginValueOn(); v; ++v) {
    if (v.isVoxelValue()) {
      put(v.getCoord(), *v);
      continue;
    }
    openvdb::CoordBBox tile;
    v.getBoundingBox(tile);
    tile.intersect(box);
    for (int z = tile.min().z(); z <= tile.max().z(); ++z)
      for (int y = tile.min().y(); y <= tile.max().y(); ++y)
        for (int x = tile.min().x(); x <= tile.max().x(); ++x) put(openvdb::Coord(x, y, z), *v);
  }
  return values;
}

}  // namespace

FieldFileContents read_vdb_field(const std::string& path, const FieldOptions& options) {
  check_options(path, options, {"grid"}, "OpenVDB");
  openvdb::initialize();
  auto it = options.find("grid");
  const std::string wanted = it == options.end() ? "" : it->second;
  std::vector<std::string> rows;
  openvdb::Vec3SGrid::Ptr grid;
  check_vdb_layout(path);
  {
    HoldBackCerr held;
    try {
      grid = read_vector_grid(path, wanted, rows);
    } catch (const std::bad_alloc&) {
      throw InputError(path, "", "OpenVDB ran out of memory reading the file (corrupt sizes?)" + held.note());
    } catch (const openvdb::Exception& e) {
      throw InputError(path, "", "cannot read OpenVDB file: " + openvdb_text(e.what()) + held.note());
    } catch (const InputError&) {
      throw;
    } catch (const UsageError&) {
      throw;
    } catch (const std::exception& e) {
      throw InputError(path, "", "cannot read OpenVDB file: " + openvdb_text(e.what()) + held.note());
    }
  }
  const std::string place = "grid '" + grid->getName() + "'";

  const openvdb::math::Transform& xf = grid->transform();
  if (!xf.isLinear())
    throw InputError(path, place, "the transform is not linear (" + xf.mapType() + "); only scale and translation");
  const openvdb::Mat4d m = xf.baseMap()->getAffineMap()->getMat4();
  for (int r = 0; r < 3; ++r)
    for (int c = 0; c < 3; ++c)
      if ((r == c && !(m(r, c) > 0)) || (r != c && m(r, c) != 0))
        throw InputError(path, place,
                         "the transform rotates, shears or mirrors the index axes; only a positive scale per axis and "
                         "a translation can become a uniform grid");

  const openvdb::CoordBBox box = grid->evalActiveVoxelBoundingBox();
  if (box.empty()) throw InputError(path, place, "has no active voxels");
  const openvdb::Coord lo = box.min(), hi = box.max();
  GridGeometry geometry;
  geometry.dims = checked_dims(path, place, std::int64_t(hi.x()) - lo.x() + 1, std::int64_t(hi.y()) - lo.y() + 1,
                               std::int64_t(hi.z()) - lo.z() + 1, sizeof(float));
  const openvdb::Vec3d o = xf.indexToWorld(lo);
  geometry.origin = {o.x(), o.y(), o.z()};
  // OpenVDB matrices act on row vectors: the scale sits on the diagonal.
  geometry.spacing = {m(0, 0), m(1, 1), m(2, 2)};
  check_uniform_geometry(path, place, geometry);

  // (checked_dims bounded the dense box, twice over for the Field's copy: two
  // active voxels far apart can make gigabytes of a file of kilobytes.)
  FieldFileContents out;
  out.field = make_grid_field(geometry, dense_values(*grid, box, geometry.dims));
  out.format = "OpenVDB, grid '" + grid->getName() + "' (" + std::to_string(grid->activeVoxelCount()) +
               " active voxels, transform " + xf.mapType() + ")";
  out.arrays = std::move(rows);
  return out;
}

}  // namespace flowscene::io

// OpenVDB files (.vdb): the first Vec3SGrid (or the one option grid=NAME names)
// becomes a UniformGrid over the grid's active voxel bounding box, node (i, j, k) at
// indexToWorld(bbox.min + (i, j, k)). Inactive voxels inside the box take the grid's
// background value, whatever an inactive voxel happens to store.
//
// The transform must map index axes onto world axes with a positive scale per axis
// (UniformScale/Scale maps with or without translation); rotated, sheared or
// frustum transforms are rejected, because a UniformGrid cannot hold them.
#include "io/field_readers.h"

#include "util/errors.h"

#include <openvdb/io/File.h>
#include <openvdb/openvdb.h>

#include <cstring>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <new>
#include <sstream>

namespace flowscene::io {

namespace {

// OpenVDB trusts the sizes and offsets in a file; a truncated file makes it read
// past the end and allocate whatever garbage says. So the file's layout (VDB file
// format: magic, version, UUID, metadata, then per grid a descriptor whose end
// offset is where the next one starts) is checked against the file size first.
class VdbLayoutCheck {
 public:
  explicit VdbLayoutCheck(const std::string& path) : path_(path), in_(path, std::ios::binary) {
    std::error_code ec;
    size_ = std::filesystem::file_size(path, ec);
    if (ec || !in_) throw InputError(path, "", "cannot open");
  }

  void run() {
    char magic[8];
    bytes(0, magic, 8, "the magic number");
    if (std::memcmp(magic, " BDV\0\0\0\0", 8) != 0) fail(0, "not an OpenVDB file (no ' BDV' magic number)");
    const std::uint32_t version = u32(8, "the file version");
    if (version > openvdb::OPENVDB_FILE_VERSION)
      fail(8, "file version " + std::to_string(version) + " is newer than this OpenVDB reads (" +
                  std::to_string(openvdb::OPENVDB_FILE_VERSION) + ")");
    if (version < openvdb::OPENVDB_FILE_VERSION_BOOST_UUID) return;  // old layouts: OpenVDB alone
    char offsets = 0;
    bytes(20, &offsets, 1, "the grid offsets flag");
    if (!offsets) return;  // a stream without offsets: nothing to check ahead of OpenVDB
    char uuid[36];
    bytes(21, uuid, sizeof uuid, "the file's UUID");
    std::uint64_t at = 21 + sizeof uuid;
    const std::uint32_t entries = u32(at, "the metadata count");
    at += 4;
    for (std::uint32_t e = 0; e < entries; ++e) {
      for (int part = 0; part < 3; ++part) at = skip_string(at, "a metadata entry");  // name, type, value
    }
    const std::uint32_t grids = u32(at, "the grid count");
    at += 4;
    for (std::uint32_t g = 0; g < grids; ++g) {
      const std::uint64_t descriptor = at;
      at = skip_string(at, "a grid name");
      at = skip_string(at, "a grid type");
      if (version >= openvdb::OPENVDB_FILE_VERSION_GRID_INSTANCING) at = skip_string(at, "a grid instance name");
      std::int64_t pos[3];
      bytes(at, reinterpret_cast<char*>(pos), sizeof pos, "the grid offsets");
      if (!(std::int64_t(at + sizeof pos) <= pos[0] && pos[0] <= pos[1] && pos[1] <= pos[2]))
        fail(at, "grid " + std::to_string(g) + ": its offsets are out of order (corrupt file)");
      if (std::uint64_t(pos[2]) > size_)
        fail(descriptor, "grid " + std::to_string(g) + " ends at byte " + std::to_string(pos[2]) + ", the file has " +
                             std::to_string(size_) + " (truncated?)");
      check_grid_header(g, version, std::uint64_t(pos[0]), std::uint64_t(pos[2]));
      at = std::uint64_t(pos[2]);  // the next descriptor follows this grid
    }
  }

 private:
  [[noreturn]] void fail(std::uint64_t at, const std::string& problem) const {
    throw InputError(path_, byte_place(std::size_t(at)), problem);
  }
  void bytes(std::uint64_t at, char* out, std::size_t n, const std::string& what) {
    if (at + n > size_) fail(at, "file ends inside " + what + " (truncated?)");
    in_.seekg(std::streamoff(at));
    in_.read(out, std::streamsize(n));
    if (!in_) fail(at, "cannot read " + what);
  }
  std::uint32_t u32(std::uint64_t at, const std::string& what) {
    unsigned char b[4];
    bytes(at, reinterpret_cast<char*>(b), 4, what);
    return std::uint32_t(b[0]) | std::uint32_t(b[1]) << 8 | std::uint32_t(b[2]) << 16 | std::uint32_t(b[3]) << 24;
  }
  // OpenVDB strings (and metadata values): a 32-bit length, then the bytes, which
  // must end by `limit` (the file's end, or the grid's).
  std::uint64_t skip_string(std::uint64_t at, const std::string& what, std::uint64_t limit = 0) {
    if (limit == 0) limit = size_;
    const std::uint64_t n = u32(at, what);
    if (at + 4 + n > limit)
      fail(at, what + " of " + std::to_string(n) + " bytes runs past the end of " +
                   (limit == size_ ? "the file" : "its grid"));
    return at + 4 + n;
  }

  // A grid starts with its compression flags, its metadata (name, type name, value
  // per entry) and its transform's type name; OpenVDB allocates each length it reads.
  void check_grid_header(std::uint32_t g, std::uint32_t version, std::uint64_t at, std::uint64_t end) {
    const std::string grid = "grid " + std::to_string(g) + ": ";
    if (version >= openvdb::OPENVDB_FILE_VERSION_SELECTIVE_COMPRESSION) at += 4;
    const std::uint32_t entries = u32(at, grid + "the metadata count");
    at += 4;
    if (double(entries) * 12 > double(end - std::min(end, at)))
      fail(at - 4, grid + std::to_string(entries) + " metadata entries cannot fit in the grid");
    for (std::uint32_t e = 0; e < entries; ++e) {
      at = skip_string(at, grid + "a metadata name", end);
      const std::uint64_t type_at = at;
      at = skip_string(at, grid + "a metadata type", end);
      const std::uint64_t value_at = at;
      at = skip_string(at, grid + "a metadata value", end);
      if (value_at - type_at == 4 + 13 && read_text(type_at + 4, 13) == "__delayedload")
        check_delayed_load(grid, value_at, end - value_at);
    }
    if (version >= openvdb::OPENVDB_FILE_VERSION_NEW_TRANSFORM) skip_string(at, grid + "the transform type", end);
  }

  std::string read_text(std::uint64_t at, std::size_t n) {
    std::string text(n, '\0');
    bytes(at, text.data(), n, "a metadata type");
    return text;
  }

  // OpenVDB's delayed-load metadata sizes its arrays by a leaf count of its own
  // (one mask byte and one 64-bit size per leaf); every leaf costs at least its
  // 64-byte value mask in the grid, which bounds a sane count.
  void check_delayed_load(const std::string& grid, std::uint64_t value_at, std::uint64_t grid_bytes) {
    const std::uint32_t size = u32(value_at, grid + "delayed-load metadata");
    if (size == 0) return;
    const std::uint32_t leaves = u32(value_at + 4, grid + "delayed-load metadata");
    if (double(leaves) * 64 > double(grid_bytes))
      fail(value_at + 4, grid + "delayed-load metadata counts " + std::to_string(leaves) +
                             " leaves, more than the grid's bytes can hold (corrupt file)");
  }

  const std::string& path_;
  std::ifstream in_;
  std::uint64_t size_ = 0;
};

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
    return text.empty() ? "" : " (OpenVDB: " + text + ")";
  }

 private:
  std::ostringstream held_;
  std::streambuf* saved_;
};

openvdb::Vec3SGrid::Ptr read_vector_grid(const std::string& path, const std::string& wanted,
                                         std::vector<std::string>& rows) {
  openvdb::io::File file(path);
  file.open(/*delayLoad=*/false);  // read everything now: no memory map, no delayed-load masks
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
  openvdb::GridBase::Ptr grid = file.readGrid(chosen);
  file.close();
  return openvdb::gridPtrCast<openvdb::Vec3SGrid>(grid);
}

}  // namespace

FieldFileContents read_vdb_field(const std::string& path, const FieldOptions& options) {
  check_options(path, options, {"grid"}, "OpenVDB");
  openvdb::initialize();
  auto it = options.find("grid");
  const std::string wanted = it == options.end() ? "" : it->second;
  std::vector<std::string> rows;
  openvdb::Vec3SGrid::Ptr grid;
  VdbLayoutCheck(path).run();
  {
    HoldBackCerr held;
    try {
      grid = read_vector_grid(path, wanted, rows);
    } catch (const std::bad_alloc&) {
      throw InputError(path, "", "OpenVDB ran out of memory reading the file (corrupt sizes?)" + held.note());
    } catch (const openvdb::Exception& e) {
      throw InputError(path, "", std::string("cannot read OpenVDB file: ") + e.what() + held.note());
    } catch (const InputError&) {
      throw;
    } catch (const UsageError&) {
      throw;
    } catch (const std::exception& e) {
      throw InputError(path, "", std::string("cannot read OpenVDB file: ") + e.what() + held.note());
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

  const GridDims d = geometry.dims;
  const openvdb::Vec3f background = grid->background();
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
  for (auto v = grid->cbeginValueOn(); v; ++v) {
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

  FieldFileContents out;
  out.field = make_grid_field(geometry, std::move(values));
  out.format = "OpenVDB, grid '" + grid->getName() + "' (" + std::to_string(grid->activeVoxelCount()) +
               " active voxels, transform " + xf.mapType() + ")";
  out.arrays = std::move(rows);
  return out;
}

}  // namespace flowscene::io

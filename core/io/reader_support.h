// What every field reader needs: whole-file loading, the memory guard, strict
// number tokens, binary scalars in either byte order, and the step from "geometry +
// vector values" to a Field.
//
// Readers decode into GridGeometry + VectorValues and call make_grid_field(), which
// picks UniformGrid (uniform, float) or RectilinearGridT<float|double>. Every size a
// file declares passes check_memory() before anything of that size is allocated, so
// a corrupt header cannot make a reader allocate without bound.
#pragma once

#include "field/field.h"
#include "field/uniform_grid.h"

#include <cstddef>
#include <cstdint>
#include <cstring>
#include <map>
#include <memory>
#include <string>
#include <string_view>
#include <vector>

namespace flowscene::io {

using FieldOptions = std::map<std::string, std::string>;

// Throws UsageError naming the first option not in allowed (format: e.g. "legacy VTK").
void check_options(const std::string& path, const FieldOptions& options, const std::vector<std::string>& allowed,
                   const std::string& format);

// The whole file; InputError when it cannot be opened or is larger than memory.
std::string read_file_bytes(const std::string& path);

// Physical memory of this machine in bytes (sysconf), the bound on any allocation.
double physical_memory_bytes();

// What this process may still allocate: physical memory, or less under an
// address-space or data limit (ulimit -v), less what it already maps.
double allocatable_bytes();

// Empty when `bytes` can be allocated; otherwise what the messages say, e.g.
// "12.6 GB, more than the 2.9 GB of memory this process may allocate".
std::string memory_shortfall(double bytes);

// Throws InputError(path, place, ...) when bytes exceed allocatable_bytes(). what names
// the thing, e.g. "a 76x49x45 grid of float vectors".
void check_memory(const std::string& path, const std::string& place, double bytes, const std::string& what);

// Node counts read from a file, checked: each in [1, 2^31), and the grid's vectors
// (value_bytes per component, times two for the copy into the Field) fit in memory.
GridDims checked_dims(const std::string& path, const std::string& place, std::int64_t nx, std::int64_t ny,
                      std::int64_t nz, std::size_t value_bytes);

std::string line_place(std::size_t line);    // "line 12"
std::string byte_place(std::size_t offset);  // "byte 4096"

// A token for a message: quoted, at most 24 characters, unprintable bytes as '?'.
std::string quote_token(std::string_view token);

// Whole-token number parsing: a leading '+' is allowed, so are nan and inf (data may
// have NaN holes); values beyond the type's range become +-inf or 0.
bool token_to_float(std::string_view token, float& out);
bool token_to_double(std::string_view token, double& out);
bool token_to_int(std::string_view token, std::int64_t& out);

// Binary scalar types as VTK names them.
enum class ScalarType { i8, u8, i16, u16, i32, u32, i64, u64, f32, f64 };
std::size_t scalar_size(ScalarType type);

// The scalar at p, stored in the given byte order, as double.
double load_scalar(const char* p, ScalarType type, bool big_endian);

// Interleaved vx, vy, vz per node, x fastest; exactly one of f, d is used.
struct VectorValues {
  bool is_double = false;
  std::vector<float> f;
  std::vector<double> d;
  std::size_t size() const { return is_double ? d.size() : f.size(); }
};

// Swaps v's values in place when they were stored in the other byte order.
void to_host_byte_order(VectorValues& v, bool big_endian);

// Decodes count binary floats (f32) or doubles (f64) at bytes into out (replacing it).
void load_vectors(const char* bytes, std::size_t count, ScalarType type, bool big_endian, VectorValues& out);

// Where the nodes are: origin + (i,j,k) * spacing when uniform, else per-axis
// coordinates (strictly increasing, finite).
struct GridGeometry {
  GridDims dims;
  bool uniform = true;
  Point3 origin;
  Vec3 spacing{1, 1, 1};
  std::vector<double> coords[3];
};

// Throws InputError(path, place, ...) unless coords are finite and strictly increasing.
void check_coordinates(const std::string& path, const std::string& place, char axis, const std::vector<double>& coords);

// Throws InputError(path, place, ...) unless origin is finite and spacing finite and
// positive on every axis with more than one node; a one-node axis gets spacing 1.
void check_uniform_geometry(const std::string& path, const std::string& place, GridGeometry& geometry);

// The Field for geometry and values (3 * dims.count() values): UniformGrid for a
// uniform grid with float values, RectilinearGridT<float|double> otherwise.
std::unique_ptr<Field> make_grid_field(const GridGeometry& geometry, VectorValues&& values);

// A one-block CurvilinearGrid (VTK STRUCTURED_GRID, StructuredGrid .vts) from node
// positions (3 per node, i fastest) and vectors (stored as float). Throws
// InputError(path, place, ...) unless every axis has at least 2 nodes and every
// position is finite.
std::unique_ptr<Field> make_curvilinear_field(const std::string& path, const std::string& place, GridDims dims,
                                              std::vector<double>&& xyz, VectorValues&& values);

}  // namespace flowscene::io

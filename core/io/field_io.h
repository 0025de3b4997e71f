// Field files: reading vector fields from disk, describing them, and writing them.
//
// read_field_file() turns a file into a Field. The format comes from the file's
// first bytes where they say it (legacy VTK, VTK XML, OpenVDB), otherwise from the
// extension:
//   .txt .dat  the text format of seed 001 (Li 2002, sec. 3.2): nx ny nz, the three
//              coordinate ranges, then one "vx vy vz" line per node
//   .vtk       legacy VTK 1.0-5.1, ASCII or BINARY: STRUCTURED_POINTS, RECTILINEAR_GRID
//   .vti .vtr  VTK XML ImageData / RectilinearGrid: ascii, base64, appended, zlib
//   .raw       float32/float64 xyz interleaved, metadata in FILE.raw.json (or FILE.json)
//   .vdb       OpenVDB: a Vec3SGrid over its active voxels
// A uniform grid with float storage becomes a UniformGrid; everything else a
// RectilinearGridT<float> or RectilinearGridT<double> (double when the file stores
// doubles), so no precision is lost on the way in.
//
// Options come from the field spec after '?': vectors=NAME picks the point array of
// a VTK file that holds several; grid=NAME picks the grid of a .vdb file. Bad input
// throws one InputError naming the file, the place (line, byte offset or key) and the
// problem; no reader allocates more than the machine's physical memory.
#pragma once

#include "field/field.h"

#include <map>
#include <memory>
#include <string>

namespace flowscene {

// Reads the field stored in path. options: the field spec's key=value options.
// Throws InputError for a missing or malformed file, UsageError for an unknown option.
std::unique_ptr<Field> read_field_file(const std::string& path, const std::map<std::string, std::string>& options);

// Multi-line text for `flowscene info FILE`: format, dimensions, bounds, spacing,
// storage type, the arrays in the file and the range of |v| over the nodes.
// Throws like read_field_file.
std::string describe_field_file(const std::string& path, const std::map<std::string, std::string>& options = {});

// Writes field to path, in the format its extension names:
//   .vti  VTK XML ImageData, appended raw little-endian, header_type UInt64
//   .vtr  VTK XML RectilinearGrid, likewise
//   .vtk  legacy VTK 3.0 BINARY (big-endian): STRUCTURED_POINTS or RECTILINEAR_GRID,
//         VECTORS "velocity"
//   .vdb  OpenVDB Vec3SGrid "velocity", voxel (i,j,k) at origin + (i,j,k) * spacing
//         (uniform grids only)
//   .raw  xyz interleaved little-endian (float32, or float64 for double storage), x
//         fastest, plus the sidecar path + ".json"
// Values are stored at the field's own precision. The file appears only when it is
// complete (written to a temporary name and renamed). Throws UsageError for an
// unknown extension or a field kind the format cannot hold, RunError when the write
// fails.
void write_field_file(const Field& field, const std::string& path);

}  // namespace flowscene

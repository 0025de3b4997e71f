// PLOT3D grid (.xyz, .bin, .g) and solution (.q) files: every common variant.
//
// A grid file holds, per block, the node coordinates x, y (and z in 3D) as arrays
// of ni*nj*nk reals, i fastest, optionally followed by an IBLANK integer per node
// (1 field point, 0 hole, < 0 fringe point interpolated from block -iblank). A
// solution (Q) file holds, per block, the free-stream header (Mach number, angle of
// attack in degrees, Reynolds number, time) and the conserved variables per node:
// density, momentum (2 or 3 components) and total energy per unit volume.
//
// Variants: binary or ASCII; little- or big-endian; with or without Fortran record
// markers (a 4-byte length before and after each record); single block or multi
// block (a leading block count); 2D or 3D; single (float32) or double precision;
// with or without IBLANK. read_plot3d() detects the variant from the bytes (record
// markers must agree, the sizes must add up to the file size exactly) unless the
// overrides fix some of it; an inconsistent file is rejected with the byte offset
// of the problem.
#pragma once

#include <optional>
#include <string>
#include <map>
#include <vector>

namespace flowscene::io {

struct Plot3DFormat {
  bool ascii = false;
  bool big_endian = false;
  bool records = true;  // Fortran record markers (binary only)
  bool multi_block = false;
  bool three_d = true;
  bool double_precision = false;
  bool iblank = false;  // grid files only
};

// Parts of the format the user fixes; unset parts are detected.
struct Plot3DOverrides {
  std::optional<bool> ascii, big_endian, records, multi_block, three_d, double_precision, iblank;
};

struct Plot3DBlock {
  int ni = 1, nj = 1, nk = 1;  // nk == 1 for a 2D block
  std::vector<double> x, y, z;  // ni*nj*nk each, i fastest; z all 0 for a 2D block
  std::vector<int> iblank;      // empty when the file has none

  // The solution, when a Q file was read.
  bool has_q = false;
  double mach = 0, alpha = 0, reynolds = 0, time = 0;
  // density, x-, y-, z-momentum, total energy per unit volume; ni*nj*nk each.
  // For a 2D block q[3] (z-momentum) is all 0: the file holds 4 variables.
  std::vector<double> q[5];

  std::size_t count() const { return std::size_t(ni) * std::size_t(nj) * std::size_t(nk); }
};

struct Plot3DData {
  Plot3DFormat grid_format, q_format;  // what was detected (or fixed) for each file
  std::vector<Plot3DBlock> blocks;
};

// Field-spec options understood by PLOT3D: q=PATH (solution file; relative paths
// are taken from the grid file's folder), format=binary|ascii, endian=big|little,
// records=fortran|none, blocks=single|multi, dims=2|3, precision=single|double,
// iblank=yes|no. Throws UsageError for an unknown key or value.
Plot3DOverrides parse_plot3d_options(const std::map<std::string, std::string>& options);

// Reads the grid and, when q_path is not empty, the solution, which must have the
// same blocks and dimensions. Throws InputError(file, "byte N", problem) for an
// inconsistent file (for ASCII files the place is "value N"); every size passes the
// memory guard (reader_support.h) before it is allocated.
Plot3DData read_plot3d(const std::string& grid_path, const std::string& q_path, const Plot3DOverrides& overrides);

// Writes data's blocks as a grid file and, when q_path is not empty and the blocks
// have solutions, a Q file, both in the given format. Files appear complete or not
// at all (util/write_file.h). Throws UsageError when the format cannot hold the
// data (more than one block in a single-block file, a 3D block in a 2D file).
void write_plot3d(const Plot3DData& data, const std::string& grid_path, const std::string& q_path,
                  const Plot3DFormat& format);

// True when the file looks like a PLOT3D grid: a binary header whose dimensions add
// up to the file size in some variant, or ASCII numbers that do. Used to pick the
// reader for files without a telling extension.
bool looks_like_plot3d_grid(const std::string& path);

}  // namespace flowscene::io

// Reading .vdb files, the same way everywhere.
#pragma once

#include <openvdb/Grid.h>

#include <string>
#include <vector>

namespace flowscene {

// OpenVDB trusts the sizes and offsets in a file: a truncated file makes it read
// past the end and allocate whatever garbage says, a corrupt chunk size makes it
// overflow a node's buffer, a corrupt count makes it loop for hours. This checks
// the file's layout against its size first (for FloatGrid and Vec3SGrid trees of
// file versions 222-224, every node, mask and value chunk, as OpenVDB will read
// them); throws InputError naming the file and the byte.
void check_vdb_layout(const std::string& path);

// OpenVDB's exception text, fit for a one-line message: OpenVDB quotes bytes of
// the file in some (a corrupt grid type name, newlines and all), so bytes other
// than printable ASCII become '?', and the text is cut at 200 characters.
std::string openvdb_text(const std::string& text);

// The named grids of one file (checked by check_vdb_layout), read whole, each
// through a stream of its own, in parallel: for a trace volume's three 64 MB grids
// this is faster than one io::File's delayed loading, and the streams seek inside a
// buffer of their own where io::File makes a system call per leaf (183 MB trace
// volume: 0.55-0.92 s -> 0.14-0.23 s). An empty name gives a null grid. Throws
// InputError naming the file (and the grid, when one is missing or unreadable),
// the first problem in `names` order whatever the schedule.
std::vector<openvdb::GridBase::Ptr> read_grids_in_parallel(const std::string& path,
                                                           const std::vector<std::string>& names);

// read_grids_in_parallel for a file the caller has just passed through
// check_vdb_layout (the check walks every tree: once is enough).
std::vector<openvdb::GridBase::Ptr> read_checked_grids_in_parallel(const std::string& path,
                                                                   const std::vector<std::string>& names);

}  // namespace flowscene

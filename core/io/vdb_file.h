// Reading .vdb files, the same way everywhere.
#pragma once

#include <openvdb/Grid.h>

#include <string>
#include <vector>

namespace flowscene {

// OpenVDB trusts the sizes and offsets in a file: a truncated file makes it read
// past the end and allocate whatever garbage says. This checks the file's layout
// against its size first; throws InputError naming the file and the byte.
void check_vdb_layout(const std::string& path);

// The named grids of one file (checked by check_vdb_layout), read whole, each
// through a stream of its own, in parallel: for a trace volume's three 64 MB grids
// this is faster than one io::File's delayed loading, and the streams seek inside a
// buffer of their own where io::File makes a system call per leaf (183 MB trace
// volume: 0.55-0.92 s -> 0.14-0.23 s). An empty name gives a null grid. Throws
// InputError naming the file (and the grid, when one is missing or unreadable),
// the first problem in `names` order whatever the schedule.
std::vector<openvdb::GridBase::Ptr> read_grids_in_parallel(const std::string& path,
                                                           const std::vector<std::string>& names);

}  // namespace flowscene

// Opening a .vdb for reading, the same way everywhere.
#pragma once

#include <openvdb/io/File.h>

#include <string>
#include <vector>

namespace flowscene {

// Opens `file` with delayed loading (leaf values are read when first touched, from
// a memory map, so callers that touch the leaves in parallel load them in
// parallel) and without OpenVDB's private copy of the file, which it otherwise
// writes for any file under 500 MB before reading a value: for a 180 MB trace
// volume that copy took longer than reading it. flowscene replaces its files by
// renaming a new one over the old, so a map of the old one stays valid.
inline void open_for_reading(openvdb::io::File& file) {
  file.setCopyMaxBytes(0);
  file.open(/*delayLoad=*/true);
}

// The named grids of one file, read whole, each by its own file handle, in
// parallel: for a trace volume's three 64 MB grids this is faster than one handle's
// delayed loading. An empty name gives a null grid. Throws InputError naming the
// file (and the grid, when one is missing or unreadable), the first problem in
// `names` order whatever the schedule.
std::vector<openvdb::GridBase::Ptr> read_grids_in_parallel(const std::string& path,
                                                           const std::vector<std::string>& names);

}  // namespace flowscene

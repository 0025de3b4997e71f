// Writes OpenVDB files whose bytes depend only on their grids.
//
// OpenVDB stamps every file with a random UUID (io::Archive::writeHeader), which
// would make two exports of the same scene differ. The UUID's 36 characters sit at
// a fixed place in the header (after magic, file version, library version and the
// grid-offsets flag); we overwrite them with a UUID-shaped hash of the rest of the
// file. Readers use the UUID only to tell files apart, which the hash still does.
#pragma once

#include <openvdb/openvdb.h>

#include <filesystem>

namespace flowscene {

// Writes grids to path atomically (temporary name, then rename). Throws RunError.
void write_vdb(const std::filesystem::path& path, const openvdb::GridPtrVec& grids);

}  // namespace flowscene

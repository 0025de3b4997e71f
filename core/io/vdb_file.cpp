#include "io/vdb_file.h"

#include "util/errors.h"

#include <openvdb/openvdb.h>
#include <tbb/parallel_for.h>

namespace flowscene {

std::vector<openvdb::GridBase::Ptr> read_grids_in_parallel(const std::string& path,
                                                           const std::vector<std::string>& names) {
  openvdb::initialize();
  {  // One look at the header first: an unreadable file or a missing grid is named once.
    openvdb::io::File file(path);
    try {
      file.open(/*delayLoad=*/false);
    } catch (const openvdb::Exception& e) {
      throw InputError(path, "", e.what());
    }
    for (const std::string& name : names)
      if (!name.empty() && !file.hasGrid(name)) throw InputError(path, "grid '" + name + "'", "no such grid in the file");
  }
  std::vector<openvdb::GridBase::Ptr> grids(names.size());
  std::vector<std::string> errors(names.size());
  tbb::parallel_for(std::size_t(0), names.size(), [&](std::size_t i) {
    if (names[i].empty()) return;
    try {
      openvdb::io::File file(path);
      file.open(/*delayLoad=*/false);
      grids[i] = file.readGrid(names[i]);
      file.close();
    } catch (const openvdb::Exception& e) {
      errors[i] = e.what();
    }
  });
  for (std::size_t i = 0; i < names.size(); ++i)
    if (!errors[i].empty()) throw InputError(path, "grid '" + names[i] + "'", errors[i]);
  return grids;
}

}  // namespace flowscene

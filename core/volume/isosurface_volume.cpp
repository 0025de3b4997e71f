#include "volume/isosurface_volume.h"

#include "util/errors.h"

#include <algorithm>
#include <cmath>
#include <sstream>

namespace flowscene {

IsosurfaceGrid make_isosurface_grid(const VoxelLattice& lattice, const std::vector<float>& values,
                                    const std::vector<unsigned char>& valid, double level, const std::string& name) {
  IsosurfaceGrid out;
  out.level = level;
  double lo = 1e300, hi = -1e300;
  for (std::size_t n = 0; n < values.size(); ++n)
    if (valid[n]) lo = std::min(lo, double(values[n])), hi = std::max(hi, double(values[n]));
  if (!(hi > level) || !(lo < level)) {
    std::ostringstream msg;
    msg << "isosurface '" << name << "': level " << level << " is outside the values' range";
    if (hi >= lo) msg << " [" << lo << ", " << hi << "]";
    msg << ", so the surface is empty";
    throw UsageError(msg.str());
  }
  // Below the level by a margin that float storage keeps: the smallest stored value.
  out.background = float(lo);

  std::vector<unsigned char> inside(values.size(), 0), keep(values.size(), 0);
  constexpr int band = 2;  // voxels kept around each inside one (volume/isosurface_volume.h)
  for (std::size_t n = 0; n < values.size(); ++n) inside[n] = valid[n] && values[n] > level;
  for (int k = 0; k < lattice.nz; ++k)
    for (int j = 0; j < lattice.ny; ++j)
      for (int i = 0; i < lattice.nx; ++i) {
        if (!inside[lattice.index(i, j, k)]) continue;
        ++out.inside_voxels;
        for (int c = std::max(0, k - band); c <= std::min(lattice.nz - 1, k + band); ++c)
          for (int b = std::max(0, j - band); b <= std::min(lattice.ny - 1, j + band); ++b)
            for (int a = std::max(0, i - band); a <= std::min(lattice.nx - 1, i + band); ++a) keep[lattice.index(a, b, c)] = 1;
      }
  // Stored voxels hold their value; an invalid one among them holds the background.
  std::vector<float> stored(values);
  for (std::size_t n = 0; n < values.size(); ++n)
    if (!valid[n]) stored[n] = out.background;
  out.grid = sparse_level_grid(lattice, stored, name, out.background, [&](std::size_t n) { return keep[n] != 0; });
  out.stored_voxels = (long long)out.grid->activeVoxelCount();
  return out;
}

}  // namespace flowscene

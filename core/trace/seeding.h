// Seed generators: where streamlines start. All are deterministic: the same
// arguments give the same seeds in the same order on every machine.
#pragma once

#include "util/vec3.h"

#include <cstdint>
#include <string>
#include <vector>

namespace flowscene {

// count points uniformly distributed in box, from a fixed-seed generator
// (SplitMix64, so the sequence does not depend on the standard library).
std::vector<Point3> seed_random_box(const Bounds3& box, int count, std::uint64_t rng_seed);

// count points evenly along the segment from a to b, both ends included.
std::vector<Point3> seed_rake(Point3 a, Point3 b, int count);

// An nx x ny x nz lattice filling box, cell-centred (no seed on the boundary).
// An axis with n = 1 puts its seeds on the box's middle plane: nz = 1 gives a
// plane grid.
std::vector<Point3> seed_grid(const Bounds3& box, int nx, int ny, int nz);

// Seeds from a CSV file: one "x,y,z" per line; a first line of column names and
// blank lines are skipped. Throws InputError naming the file and line.
std::vector<Point3> read_seeds_csv(const std::string& path);

}  // namespace flowscene

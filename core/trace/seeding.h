// Seed generators: where streamlines start. All are deterministic: the same
// arguments give the same seeds in the same order on every machine.
#pragma once

#include "util/vec3.h"

#include <cstdint>
#include <vector>

namespace flowscene {

// count points uniformly distributed in box, from a fixed-seed generator
// (SplitMix64, so the sequence does not depend on the standard library).
std::vector<Point3> seed_random_box(const Bounds3& box, int count, std::uint64_t rng_seed);

// count points evenly along the segment from a to b, both ends included.
std::vector<Point3> seed_rake(Point3 a, Point3 b, int count);

}  // namespace flowscene

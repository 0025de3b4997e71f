// Stateless hashing to numbers: the same inputs give the same values on every
// machine and in any order of evaluation (noise textures, streamline identifiers).
#pragma once

#include <cstdint>

namespace flowscene {

// splitmix64's finalizer (Steele, Lea & Flood 2014): every input bit reaches every
// output bit, so neighbouring inputs get unrelated values.
inline std::uint64_t mix64(std::uint64_t x) {
  x ^= x >> 30;
  x *= 0xbf58476d1ce4e5b9ULL;
  x ^= x >> 27;
  x *= 0x94d049bb133111ebULL;
  return x ^ (x >> 31);
}

// Uniform in [0, 1) from lattice point (i, j, k) and a key.
inline double hash01(std::int64_t i, std::int64_t j, std::int64_t k, std::uint64_t key) {
  std::uint64_t h = mix64(key ^ std::uint64_t(i));
  h = mix64(h ^ std::uint64_t(j));
  h = mix64(h ^ std::uint64_t(k));
  return double(h >> 11) * 0x1p-53;
}

}  // namespace flowscene

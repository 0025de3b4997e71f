#include "trace/seeding.h"

namespace flowscene {

namespace {
// SplitMix64 (Steele, Lea, Flood 2014): tiny, fast, fully specified.
std::uint64_t splitmix64(std::uint64_t& state) {
  std::uint64_t z = (state += 0x9E3779B97F4A7C15ull);
  z = (z ^ (z >> 30)) * 0xBF58476D1CE4E5B9ull;
  z = (z ^ (z >> 27)) * 0x94D049BB133111EBull;
  return z ^ (z >> 31);
}
double unit_double(std::uint64_t& state) { return double(splitmix64(state) >> 11) * 0x1.0p-53; }
}  // namespace

std::vector<Point3> seed_random_box(const Bounds3& box, int count, std::uint64_t rng_seed) {
  std::vector<Point3> seeds;
  seeds.reserve(count > 0 ? count : 0);
  std::uint64_t state = rng_seed;
  Vec3 e = box.extent();
  for (int n = 0; n < count; ++n) {
    double u = unit_double(state), v = unit_double(state), w = unit_double(state);
    seeds.push_back(box.min + Vec3{u * e.x, v * e.y, w * e.z});
  }
  return seeds;
}

std::vector<Point3> seed_rake(Point3 a, Point3 b, int count) {
  std::vector<Point3> seeds;
  for (int n = 0; n < count; ++n) {
    double t = count > 1 ? double(n) / (count - 1) : 0.5;
    seeds.push_back(a + (b - a) * t);
  }
  return seeds;
}

}  // namespace flowscene

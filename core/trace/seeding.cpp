#include "trace/seeding.h"

#include "util/errors.h"

#include <charconv>
#include <cmath>
#include <fstream>
#include <sstream>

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

std::vector<Point3> seed_grid(const Bounds3& box, int nx, int ny, int nz) {
  std::vector<Point3> seeds;
  const Vec3 e = box.extent();
  for (int k = 0; k < nz; ++k)
    for (int j = 0; j < ny; ++j)
      for (int i = 0; i < nx; ++i)
        seeds.push_back(box.min + Vec3{e.x * (i + 0.5) / nx, e.y * (j + 0.5) / ny, e.z * (k + 0.5) / nz});
  return seeds;
}

std::vector<Point3> read_seeds_csv(const std::string& path) {
  std::ifstream in(path);
  if (!in) throw InputError(path, "", "cannot open seed file");
  std::vector<Point3> seeds;
  std::string line;
  for (int number = 1; std::getline(in, line); ++number) {
    if (!line.empty() && line.back() == '\r') line.pop_back();
    if (line.find_first_not_of(" \t") == std::string::npos) continue;
    std::vector<double> v;
    std::stringstream ss(line);
    bool numeric = true;
    for (std::string cell; std::getline(ss, cell, ',');) {
      std::size_t b = cell.find_first_not_of(" \t"), e = cell.find_last_not_of(" \t");
      cell = b == std::string::npos ? "" : cell.substr(b, e - b + 1);
      double x = 0;
      auto [ptr, ec] = std::from_chars(cell.data(), cell.data() + cell.size(), x);
      if (cell.empty() || ec != std::errc() || ptr != cell.data() + cell.size() || !std::isfinite(x)) numeric = false;
      v.push_back(x);
    }
    if (!numeric && seeds.empty() && number == 1) continue;  // a header line
    if (!numeric || v.size() != 3)
      throw InputError(path, "line " + std::to_string(number), "expected three numbers x,y,z, got '" + line + "'");
    seeds.push_back({v[0], v[1], v[2]});
    if (seeds.size() > 100'000'000) throw InputError(path, "line " + std::to_string(number), "more than 1e8 seeds");
  }
  if (seeds.empty()) throw InputError(path, "", "no seeds");
  return seeds;
}

}  // namespace flowscene

// floor_int, ceil_int and floor_div against the library's floor, on the values where a
// truncating conversion and a floor differ: negatives, integers, just below them
// (inputs whose floor is out of the integer's range are undefined for both).
#include "shape/thick_line.h"
#include "util/floor_int.h"

#include <gtest/gtest.h>

#include <bit>
#include <cmath>
#include <cstdint>
#include <limits>
#include <random>
#include <vector>

namespace flowscene {
namespace {

TEST(FloorInt, EqualsTheLibraryFloor) {
  const std::vector<double> edges = {0.0, -0.0, 0.5, -0.5, 1.0, -1.0, 1e-300, -1e-300, 7.999999999999999, -7.999999999999999,
                            8.0, -8.0, 2147483647.0, 2147483646.5, -2147483648.0, -2147483647.5};
  std::vector<double> xs = edges;
  for (double x : edges) xs.push_back(std::nextafter(x, -1e300)), xs.push_back(std::nextafter(x, 1e300));
  std::mt19937_64 rng(5);
  std::uniform_real_distribution<double> wide(-3e9, 3e9), narrow(-20, 20);
  for (int n = 0; n < 100000; ++n) xs.push_back(n % 2 ? wide(rng) : narrow(rng));
  for (double x : xs) {
    if (std::floor(x) >= -2147483648.0 && std::floor(x) < 2147483648.0) {
      ASSERT_EQ(floor_int(x), int(std::floor(x))) << x;
    }
    ASSERT_EQ(floor_int<long>(x), long(std::floor(x))) << x;
    if (std::ceil(x) >= -2147483648.0 && std::ceil(x) < 2147483648.0) {
      ASSERT_EQ(ceil_int(x), int(std::ceil(x))) << x;
    }
  }
}

// trace_param_of's fraction, now taken with floor_int, against w - std::floor(w)
// to the bit, signed zeros included.
TEST(FloorInt, TraceParamMatchesTheLibraryFloor) {
  auto reference = [](double s, double L) {
    const double w = s / L, f = w - std::floor(w);
    return f < 1.0 ? f : 0.0;
  };
  std::vector<double> ss = {0.0, -0.0, 0.1, -0.1, 0.25, -0.25, 1e-300, -1e-300, 3.0, -3.0, 1e17, -1e17};
  std::mt19937_64 rng(9);
  std::uniform_real_distribution<double> arc(-50, 50);
  for (int n = 0; n < 20000; ++n) ss.push_back(arc(rng));
  for (double L : {0.1, 0.25, 1.0 / 3})
    for (double s : ss) {
      const double a = trace_param_of(s, L), b = reference(s, L);
      ASSERT_EQ(std::bit_cast<std::uint64_t>(a), std::bit_cast<std::uint64_t>(b)) << s << " / " << L;
    }
}

TEST(FloorInt, FloorDivRoundsDown) {
  for (int n = -100; n <= 100; ++n)
    for (int d : {1, 3, 8}) ASSERT_EQ(floor_div(n, d), int(std::floor(double(n) / d))) << n << " / " << d;
  EXPECT_EQ(floor_div(std::numeric_limits<int>::min(), 8), std::numeric_limits<int>::min() / 8);
}

}  // namespace
}  // namespace flowscene

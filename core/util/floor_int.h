// floor(x) as an integer without a call into libm: on the x86-64 baseline that
// flowscene builds for, std::floor is a library call (it is one instruction only
// from SSE4.1 on), and the tracer, the placement grid and the ray marcher call it
// per step or sample. Equal to Int(std::floor(x)) for every x, NaN included (the
// conversion's result for x out of range is left to std::floor's path).
#pragma once

#include <cmath>
#include <limits>

namespace flowscene {

template <typename Int = int>
[[gnu::always_inline]] inline Int floor_int(double x) {
  constexpr double lo = double(std::numeric_limits<Int>::min()), hi = -lo;  // [-2^(n-1), 2^(n-1))
  if (!(x >= lo && x < hi)) return Int(std::floor(x));
  const Int i = Int(x);  // truncation toward zero, exact in range
  return i - (double(i) > x ? 1 : 0);
}

// ceil(x) as an integer, as floor_int.
template <typename Int = int>
[[gnu::always_inline]] inline Int ceil_int(double x) {
  constexpr double lo = double(std::numeric_limits<Int>::min()), hi = -lo;
  if (!(x > lo - 1 && x < hi - 1)) return Int(std::ceil(x));  // (below hi - 1: i + 1 cannot overflow)
  const Int i = Int(x);
  return i + (double(i) < x ? 1 : 0);
}

// floor(n / d) for d > 0 (C++'s / truncates toward zero).
inline int floor_div(int n, int d) {
  const int q = n / d;
  return q - ((n % d != 0) && (n < 0) ? 1 : 0);
}

}  // namespace flowscene

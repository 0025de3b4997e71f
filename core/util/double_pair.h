// Two doubles as one SSE2 register (GCC's and Clang's vector extension), and a
// load of two adjacent floats into one: the trilinear lerps of the uniform grid
// and of the ray marchers' dense volumes work on such pairs.
#pragma once

#if defined(__SSE2__)
#include <emmintrin.h>  // the x86-64 baseline
#endif

namespace flowscene {

using DoublePair = double __attribute__((vector_size(16)));

// {p[0], p[1]} as doubles (exact): one 8-byte load and one conversion, where
// GCC made four instructions of DoublePair{p[0], p[1]}.
[[gnu::always_inline]] inline DoublePair load_double_pair(const float* p) {
#if defined(__SSE2__)
  return DoublePair(_mm_cvtps_pd(_mm_castsi128_ps(_mm_loadl_epi64(reinterpret_cast<const __m128i*>(p)))));
#else
  return DoublePair{double(p[0]), double(p[1])};
#endif
}

}  // namespace flowscene

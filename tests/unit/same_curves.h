// Asserts that two curve sets are the same bits: offsets, terminations and every
// per-point array. For the tests that trace the same seeds two ways.
#pragma once

#include "trace/curve_set.h"

#include <gtest/gtest.h>

namespace flowscene::testing {

inline void expect_same_curves(const CurveSet& a, const CurveSet& b) {
  ASSERT_EQ(a.offsets, b.offsets);
  EXPECT_EQ(a.termination, b.termination);
  EXPECT_EQ(a.termination_start, b.termination_start);
  for (std::size_t i = 0; i < a.points(); ++i) {
    ASSERT_EQ(a.positions[i].x, b.positions[i].x) << i;
    ASSERT_EQ(a.positions[i].y, b.positions[i].y) << i;
    ASSERT_EQ(a.positions[i].z, b.positions[i].z) << i;
    ASSERT_EQ(a.arc_length[i], b.arc_length[i]) << i;
    ASSERT_EQ(a.speed[i], b.speed[i]) << i;
    ASSERT_EQ(a.time[i], b.time[i]) << i;
  }
}

}  // namespace flowscene::testing

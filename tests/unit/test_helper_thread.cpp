// The helper thread behind placement's parallel directions: both halves run, on
// two threads, every time; an exception from either reaches the caller, and the
// helper serves the next pair after it.
#include "util/helper_thread.h"

#include <gtest/gtest.h>

#include <chrono>
#include <stdexcept>
#include <thread>

namespace flowscene {
namespace {

TEST(HelperThread, RunsBothHalvesOnTwoThreads) {
  HelperThread helper;
  long here_sum = 0, there_sum = 0;
  std::thread::id here_id, there_id;
  for (int i = 1; i <= 20000; ++i) {
    helper.run_pair([&] { here_sum += i, here_id = std::this_thread::get_id(); },
                    [&] { there_sum += 2 * i, there_id = std::this_thread::get_id(); });
    // Each pair's writes are visible when run_pair returns.
    ASSERT_EQ(there_sum, 2 * here_sum) << i;
  }
  EXPECT_EQ(here_sum, 20000L * 20001 / 2);
  EXPECT_EQ(here_id, std::this_thread::get_id());
  EXPECT_NE(there_id, here_id);
}

TEST(HelperThread, WakesAfterSleeping) {
  HelperThread helper;
  int runs = 0;
  for (int i = 0; i < 3; ++i) {
    // Long past the spinning: the helper has gone to sleep and must be woken.
    std::this_thread::sleep_for(std::chrono::milliseconds(20));
    helper.run_pair([] {}, [&] { ++runs; });
  }
  EXPECT_EQ(runs, 3);
}

TEST(HelperThread, PassesExceptionsOn) {
  HelperThread helper;
  bool here_ran = false;
  EXPECT_THROW(helper.run_pair([&] { here_ran = true; }, [] { throw std::runtime_error("there"); }),
               std::runtime_error);
  EXPECT_TRUE(here_ran);
  bool there_ran = false;
  try {
    helper.run_pair([] { throw std::logic_error("here"); }, [&] { there_ran = true; });
    ADD_FAILURE() << "no exception";
  } catch (const std::logic_error& e) {
    EXPECT_STREQ(e.what(), "here");
  }
  EXPECT_TRUE(there_ran) << "the helper's half still runs when the caller's throws";
  int after = 0;
  helper.run_pair([&] { ++after; }, [&] { ++after; });
  EXPECT_EQ(after, 2);
}

}  // namespace
}  // namespace flowscene

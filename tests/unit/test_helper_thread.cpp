// The helper thread behind placement's parallel directions: both halves run, on
// two threads, every time; an exception from either reaches the caller, and the
// helper serves the next pair after it.
#include "util/helper_thread.h"

#include <gtest/gtest.h>

#include <atomic>
#include <chrono>
#include <stdexcept>
#include <thread>

namespace flowscene {
namespace {

TEST(HelperThread, RunsEachHalfOnce) {
  HelperThread helper;
  long here_sum = 0, there_sum = 0;
  for (int i = 1; i <= 20000; ++i) {
    // there() runs on the helper, or here when the helper had not started it.
    helper.run_pair([&] { here_sum += i; }, [&] { there_sum += 2 * i; });
    // Each pair's writes are visible when run_pair returns.
    ASSERT_EQ(there_sum, 2 * here_sum) << i;
  }
  EXPECT_EQ(here_sum, 20000L * 20001 / 2);
}

TEST(HelperThread, RunsTheOtherHalfOnTheHelper) {
  HelperThread helper;
  for (int i = 0; i < 100; ++i) {
    // here() waits until there() has started, so there() cannot be taken back.
    std::atomic<bool> started{false};
    std::thread::id there_id;
    bool waited_too_long = false;
    helper.run_pair(
        [&] {
          const auto give_up = std::chrono::steady_clock::now() + std::chrono::seconds(10);
          while (!started.load() && !waited_too_long) waited_too_long = std::chrono::steady_clock::now() > give_up;
        },
        [&] { there_id = std::this_thread::get_id(), started = true; });
    ASSERT_FALSE(waited_too_long) << "the helper never started its half";
    ASSERT_NE(there_id, std::this_thread::get_id());
  }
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
  // Both throw: here()'s exception wins, and the helper's is not left over for
  // the next pair.
  EXPECT_THROW(helper.run_pair([] { throw std::logic_error("here"); }, [] { throw std::runtime_error("there"); }),
               std::logic_error);
  EXPECT_NO_THROW(helper.run_pair([] {}, [] {}));
}

}  // namespace
}  // namespace flowscene

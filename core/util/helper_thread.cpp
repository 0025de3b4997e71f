#include "util/helper_thread.h"

#include <tbb/global_control.h>

#if defined(__SSE2__)
#include <emmintrin.h>
#endif

namespace flowscene {

namespace {

// About 50 microseconds of spinning on this machine's pause: longer than the gaps
// between placement's candidate lines, short enough not to hold a core for long.
constexpr int spins_before_sleeping = 1 << 12;

void relax() {
#if defined(__SSE2__)
  _mm_pause();
#else
  std::this_thread::yield();
#endif
}

// Waits until `state` holds `wanted` or `other`, spinning first; returns which.
int wait_for(std::atomic<int>& state, int wanted, int other) {
  for (int spin = 0;; ++spin) {
    const int s = state.load(std::memory_order_acquire);
    if (s == wanted || s == other) return s;
    if (spin < spins_before_sleeping) relax();
    else state.wait(s, std::memory_order_acquire);
  }
}

}  // namespace

HelperThread::HelperThread() : thread_([this] { loop(); }) {}

HelperThread::~HelperThread() {
  state_.store(quit, std::memory_order_release);
  state_.notify_one();
  thread_.join();
}

bool HelperThread::worthwhile() {
  return std::thread::hardware_concurrency() >= 2 &&
         tbb::global_control::active_value(tbb::global_control::max_allowed_parallelism) >= 2;
}

void HelperThread::post() {
  state_.store(posted, std::memory_order_release);  // publishes job_, job_arg_
  state_.notify_one();
}

void HelperThread::wait_done() {
  wait_for(state_, done, done);
  state_.store(idle, std::memory_order_relaxed);  // only this thread posts next
}

void HelperThread::loop() {
  for (;;) {
    if (wait_for(state_, posted, quit) == quit) return;
    try {
      job_(job_arg_);
    } catch (...) {
      there_error_ = std::current_exception();
    }
    state_.store(done, std::memory_order_release);  // publishes the job's writes
    state_.notify_one();
  }
}

}  // namespace flowscene

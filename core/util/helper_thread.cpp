#include "util/helper_thread.h"

#include <tbb/global_control.h>

#include <chrono>

#if defined(__SSE2__)
#include <emmintrin.h>
#endif

namespace flowscene {

namespace {

// Longer than the gaps between placement's candidate lines (10-20 microseconds on
// the 2-core machine), short enough not to hold a core for long. The first part
// spins on the CPU's pause; the rest yields, so a thread sharing this core runs.
constexpr auto spin = std::chrono::microseconds(5), yield_spin = std::chrono::microseconds(50);

void relax() {
#if defined(__SSE2__)
  _mm_pause();
#else
  std::this_thread::yield();
#endif
}

// Waits until `state` holds `wanted` or `other`, spinning first; returns which.
int wait_for(std::atomic<int>& state, int wanted, int other) {
  const auto start = std::chrono::steady_clock::now();
  for (int round = 0;; ++round) {
    const int s = state.load(std::memory_order_acquire);
    if (s == wanted || s == other) return s;
    if (round % 16 != 15) {
      relax();
      continue;
    }
    const auto waited = std::chrono::steady_clock::now() - start;
    if (waited < spin) relax();
    else if (waited < yield_spin) std::this_thread::yield();
    else state.wait(s, std::memory_order_acquire);
  }
}

}  // namespace

HelperThread::HelperThread() : thread_([this] { loop(); }) {}

HelperThread::~HelperThread() {
  state_.store(quit, std::memory_order_seq_cst);
  state_.notify_one();
  thread_.join();
}

bool HelperThread::worthwhile() {
  return std::thread::hardware_concurrency() >= 2 &&
         tbb::global_control::active_value(tbb::global_control::max_allowed_parallelism) >= 2;
}

// The stores that a waiter may sleep on are sequentially consistent: the notify
// after them then cannot miss a thread that has just gone to sleep.
void HelperThread::post() {
  state_.store(posted, std::memory_order_seq_cst);  // publishes job_, job_arg_
  state_.notify_one();
}

bool HelperThread::take_back() {
  int expected = posted;
  return state_.compare_exchange_strong(expected, idle, std::memory_order_acq_rel);
}

void HelperThread::wait_done() {
  wait_for(state_, done, done);
  state_.store(idle, std::memory_order_relaxed);  // only this thread posts next
}

void HelperThread::loop() {
  for (;;) {
    if (wait_for(state_, posted, quit) == quit) return;
    // The caller may have taken the job back meanwhile: then wait for the next.
    int expected = posted;
    if (!state_.compare_exchange_strong(expected, running, std::memory_order_acq_rel)) continue;
    try {
      job_(job_arg_);
    } catch (...) {
      there_error_ = std::current_exception();
    }
    state_.store(done, std::memory_order_seq_cst);  // publishes the job's writes
    state_.notify_one();
  }
}

}  // namespace flowscene

// One extra thread for fork-join pairs too short for a task scheduler.
//
// Evenly spaced placement traces one candidate line at a time, and each line's
// two directions take some 25 microseconds each on the tornado. Handed to TBB as
// two tasks (parallel_invoke), the second was never taken by another thread: the
// sleeping worker woke after the caller had done both (counted: 0 of 15,000). This
// thread waits spinning for a while after each job, so the next job, a few
// microseconds later, starts at once; after a longer pause it sleeps. A job the
// helper has not started when the caller is free, the caller takes back and runs
// itself: without a second free core, pairs run one half after the other.
#pragma once

#include <atomic>
#include <exception>
#include <thread>
#include <utility>

namespace flowscene {

class HelperThread {
 public:
  HelperThread();
  ~HelperThread();
  HelperThread(const HelperThread&) = delete;
  HelperThread& operator=(const HelperThread&) = delete;

  // Runs here() on this thread and there() on the helper (or here, if the helper
  // has not started it by the time here() is done), and returns when both have
  // finished; an exception from either is rethrown here (here()'s first). While
  // the helper still runs there(), this thread calls meanwhile() until it returns
  // false: work that may run beside there() (each call short).
  template <typename Here, typename There, typename Meanwhile>
  void run_pair(Here&& here, There&& there, Meanwhile&& meanwhile) {
    job_ = [](void* f) { (*static_cast<std::remove_reference_t<There>*>(f))(); };
    job_arg_ = &there;
    post();
    std::exception_ptr here_error, there_error;
    try {
      here();
    } catch (...) {
      here_error = std::current_exception();
    }
    if (take_back()) {
      try {
        there();
      } catch (...) {
        there_error = std::current_exception();
      }
    } else {
      try {
        while (state_.load(std::memory_order_acquire) != done && meanwhile()) {
        }
      } catch (...) {
        if (!here_error) here_error = std::current_exception();
      }
      wait_done();
      there_error = std::exchange(there_error_, nullptr);
    }
    if (here_error) std::rethrow_exception(here_error);
    if (there_error) std::rethrow_exception(there_error);
  }

  template <typename Here, typename There>
  void run_pair(Here&& here, There&& there) {
    run_pair(here, there, [] { return false; });
  }

  // Whether a helper thread can run beside this one: TBB's thread limit (the
  // CLI's --threads) and the hardware both allow two.
  static bool worthwhile();

 private:
  enum State : int { idle, posted, running, done, quit };
  void post();
  bool take_back();  // posted -> idle, if the helper has not started the job
  void wait_done();
  void loop();

  std::atomic<int> state_{idle};
  void (*job_)(void*) = nullptr;
  void* job_arg_ = nullptr;
  std::exception_ptr there_error_;
  std::thread thread_;
};

}  // namespace flowscene

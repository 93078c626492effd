// WorkQueue: hands work from DDS reader callbacks to lamem-inspect's main
// thread, so callbacks return at once and output (terminal, file) never
// stalls a DDS thread. Thread-safe: Post() from any thread, Drain() from one.
#pragma once

#include <chrono>
#include <condition_variable>
#include <deque>
#include <functional>
#include <mutex>

namespace lamem::inspect {

class WorkQueue {
 public:
  void Post(std::function<void()> f) {
    {
      std::lock_guard<std::mutex> lock(mu_);
      work_.push_back(std::move(f));
    }
    cv_.notify_one();
  }
  // Waits up to `wait` for work, then runs queued items (outside the lock)
  // while keep_going() holds. Returns the number run.
  template <class Pred>
  int Drain(std::chrono::milliseconds wait, Pred keep_going) {
    std::unique_lock<std::mutex> lock(mu_);
    cv_.wait_for(lock, wait, [&] { return !work_.empty(); });
    int n = 0;
    while (!work_.empty() && keep_going()) {
      auto f = std::move(work_.front());
      work_.pop_front();
      lock.unlock();
      f();
      ++n;
      lock.lock();
    }
    return n;
  }

 private:
  std::mutex mu_;
  std::condition_variable cv_;
  std::deque<std::function<void()>> work_;
};

}  // namespace lamem::inspect

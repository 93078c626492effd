// Collector<T>: a reader callback that stores samples for a test to await.
// Thread-safe: the transport thread pushes, the test thread waits.
#pragma once

#include <chrono>
#include <condition_variable>
#include <functional>
#include <mutex>
#include <vector>

namespace lamem::testing {

template <class T>
class Collector {
 public:
  std::function<void(T&&)> Callback() {
    return [this](T&& m) {
      std::lock_guard<std::mutex> lock(mu_);
      items_.push_back(std::move(m));
      cv_.notify_all();
    };
  }
  // Waits until some stored sample satisfies pred; returns a copy of it via out.
  bool WaitFor(const std::function<bool(const T&)>& pred, std::chrono::milliseconds timeout, T* out = nullptr) {
    std::unique_lock<std::mutex> lock(mu_);
    bool ok = cv_.wait_for(lock, timeout, [&] {
      for (const auto& m : items_) if (pred(m)) { if (out) *out = m; return true; }
      return false;
    });
    return ok;
  }
  bool WaitCount(size_t n, std::chrono::milliseconds timeout) {
    std::unique_lock<std::mutex> lock(mu_);
    return cv_.wait_for(lock, timeout, [&] { return items_.size() >= n; });
  }
  std::vector<T> Items() {
    std::lock_guard<std::mutex> lock(mu_);
    return items_;
  }
  // The stored samples, removed: the next wait starts from none.
  std::vector<T> Take() {
    std::lock_guard<std::mutex> lock(mu_);
    std::vector<T> out;
    out.swap(items_);
    return out;
  }
  size_t Size() {
    std::lock_guard<std::mutex> lock(mu_);
    return items_.size();
  }

 private:
  std::mutex mu_;
  std::condition_variable cv_;
  std::vector<T> items_;
};

}  // namespace lamem::testing

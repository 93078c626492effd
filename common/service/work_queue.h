// WorkQueue: hands work from DDS callbacks to a service's own worker thread.
//
// Reader callbacks must return quickly (common/transport/transport.h), so a
// service posts each received message here and its single worker runs the
// model. Bounded: when full, Post() drops the oldest task and returns false,
// so a stalled stage reports overload instead of growing without limit. A
// dropped task's `on_drop` runs (on the posting thread, outside the lock):
// the service answers the dropped request with a ServiceError (host.h), so
// nothing disappears silently.
// Thread-safe: any thread may Post(); one internal worker runs tasks in order.
#pragma once

#include <condition_variable>
#include <cstddef>
#include <deque>
#include <functional>
#include <cstdint>
#include <mutex>
#include <thread>

namespace lamem::service {

class WorkQueue {
 public:
  explicit WorkQueue(size_t capacity = 256);
  ~WorkQueue();  // drains nothing: pending tasks are dropped, the running one finishes
  WorkQueue(const WorkQueue&) = delete;
  WorkQueue& operator=(const WorkQueue&) = delete;

  bool Post(std::function<void()> task, std::function<void()> on_drop = nullptr);
  size_t Pending() const;
  void Stop();

 private:
  void Run();
  const size_t capacity_;
  mutable std::mutex mu_;
  std::condition_variable cv_;
  struct Task {
    std::function<void()> run, on_drop;
  };
  std::deque<Task> tasks_;
  uint64_t dropped_ = 0;
  bool stop_ = false;
  std::thread worker_;
};

}  // namespace lamem::service

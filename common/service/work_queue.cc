#include "common/service/work_queue.h"

#include <optional>

#include "common/log.h"

namespace lamem::service {

WorkQueue::WorkQueue(size_t capacity) : capacity_(capacity), worker_([this] { Run(); }) {}

WorkQueue::~WorkQueue() { Stop(); }

void WorkQueue::Stop() {
  {
    std::lock_guard<std::mutex> lock(mu_);
    stop_ = true;
    tasks_.clear();
  }
  cv_.notify_all();
  if (worker_.joinable()) worker_.join();
}

bool WorkQueue::Post(std::function<void()> task, std::function<void()> on_drop) {
  std::optional<Task> dropped;
  uint64_t total = 0;
  {
    std::lock_guard<std::mutex> lock(mu_);
    if (stop_) return false;
    if (tasks_.size() >= capacity_) {
      dropped = std::move(tasks_.front());
      tasks_.pop_front();
      total = ++dropped_;
    }
    tasks_.push_back({std::move(task), std::move(on_drop)});
  }
  cv_.notify_one();
  if (dropped) {
    log::Get()->warn("event=queue_overflow capacity={} dropped=oldest total_dropped={} answered={}", capacity_, total,
                     dropped->on_drop ? "yes" : "no");
    if (dropped->on_drop) dropped->on_drop();
  }
  return !dropped;
}

size_t WorkQueue::Pending() const {
  std::lock_guard<std::mutex> lock(mu_);
  return tasks_.size();
}

void WorkQueue::Run() {
  for (;;) {
    std::function<void()> task;
    {
      std::unique_lock<std::mutex> lock(mu_);
      cv_.wait(lock, [&] { return stop_ || !tasks_.empty(); });
      if (stop_) return;
      task = std::move(tasks_.front().run);
      tasks_.pop_front();
    }
    try {
      task();
    } catch (const std::exception& e) {
      log::Get()->error("event=task_exception what=\"{}\"", e.what());
    } catch (...) {
      log::Get()->error("event=task_exception what=unknown");
    }
  }
}

}  // namespace lamem::service

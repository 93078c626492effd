#include "common/service/work_queue.h"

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

bool WorkQueue::Post(std::function<void()> task) {
  bool dropped = false;
  {
    std::lock_guard<std::mutex> lock(mu_);
    if (stop_) return false;
    if (tasks_.size() >= capacity_) {
      tasks_.pop_front();
      dropped = true;
    }
    tasks_.push_back(std::move(task));
  }
  cv_.notify_one();
  if (dropped) log::Get()->warn("event=queue_overflow capacity={} dropped=oldest", capacity_);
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
      task = std::move(tasks_.front());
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

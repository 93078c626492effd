// StepCache<V>: the last results a stage produced, per (episode, step).
//
// Every stage answers a repeated (episode, step) with the result it gave the
// first time, so a robot may retry a step whose reply was lost without the
// stage computing it twice (or the memory service writing a vault twice).
// Keeps the most recent `per_episode` steps of each episode. Thread-safe.
#pragma once

#include <cstdint>
#include <map>
#include <mutex>
#include <optional>
#include <unordered_map>

namespace lamem::service {

template <class V>
class StepCache {
 public:
  explicit StepCache(size_t per_episode = 8) : per_episode_(per_episode) {}

  std::optional<V> Find(int64_t episode, int32_t step) const {
    std::lock_guard<std::mutex> lock(mu_);
    auto e = map_.find(episode);
    if (e == map_.end()) return std::nullopt;
    auto s = e->second.find(step);
    if (s == e->second.end()) return std::nullopt;
    return s->second;
  }
  void Put(int64_t episode, int32_t step, V value) {
    std::lock_guard<std::mutex> lock(mu_);
    auto& steps = map_[episode];
    steps[step] = std::move(value);
    while (steps.size() > per_episode_) steps.erase(steps.begin());  // oldest step first
  }
  void Erase(int64_t episode) {
    std::lock_guard<std::mutex> lock(mu_);
    map_.erase(episode);
  }

 private:
  const size_t per_episode_;
  mutable std::mutex mu_;
  std::unordered_map<int64_t, std::map<int32_t, V>> map_;
};

}  // namespace lamem::service

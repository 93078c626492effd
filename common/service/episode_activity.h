// EpisodeActivity: which episodes a stateless-looking stage (encoder,
// reasoner, action expert) holds per-episode caches for, and since when they
// were last touched, so that those caches are bounded: at most `cap`
// episodes at once (a request of one more is refused with
// RESOURCE_EXHAUSTED instead of growing without limit) and an episode idle
// for `idle_timeout` is handed back by Expired() for the stage to free, as
// an ended one is (robots that vanish without an end no longer leak).
// Thread-safety: none; the service's worker thread only.
#pragma once

#include <chrono>
#include <cstdint>
#include <map>
#include <string>
#include <vector>

#include "common/status.h"

namespace lamem::service {

class EpisodeActivity {
 public:
  using Clock = std::chrono::steady_clock;
  EpisodeActivity(size_t cap, std::chrono::milliseconds idle_timeout) : cap_(cap), idle_(idle_timeout) {}

  // Marks `episode` active; kResourceExhausted when it is new and `cap` are held.
  Status Touch(int64_t episode, Clock::time_point now = Clock::now()) {
    auto it = last_.find(episode);
    if (it == last_.end() && last_.size() >= cap_) {
      return {ErrorCode::kResourceExhausted, std::to_string(last_.size()) +
                                                 " episodes are held, the cap of this service "
                                                 "(--max-open-episodes); end an episode first"};
    }
    last_[episode] = now;
    return Status::Ok();
  }
  bool Holds(int64_t episode) const { return last_.count(episode) > 0; }
  void Forget(int64_t episode) { last_.erase(episode); }
  // Episodes untouched for idle_timeout (none when it is 0); forgotten here.
  std::vector<int64_t> Expired(Clock::time_point now = Clock::now()) {
    std::vector<int64_t> out;
    if (idle_.count() <= 0) return out;
    for (auto it = last_.begin(); it != last_.end();) {
      if (now - it->second >= idle_) {
        out.push_back(it->first);
        it = last_.erase(it);
      } else {
        ++it;
      }
    }
    return out;
  }
  size_t size() const { return last_.size(); }

 private:
  size_t cap_;
  std::chrono::milliseconds idle_;
  std::map<int64_t, Clock::time_point> last_;
};

}  // namespace lamem::service

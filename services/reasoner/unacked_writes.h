// UnackedWrites: the reasoner's copy of each episode's latest ActionTokens,
// kept until the memory service acknowledges the vault write they carry.
//
// ActionTokens(e, t) go to the action expert and, as step t's vault write, to
// the memory service at once. If the memory process dies after the action
// expert used them but before it committed the write, the robot moves on to
// step t+1 and the restarted memory would wait for a write nobody sends.
// VaultState(e) is the acknowledgement:
//  * last_step >= t                     the write is durable: drop the copy;
//  * last_step <  t, published after    the memory lost it: send it again;
//    the copy was sent (stamp_ns)
//  * last_step <  t, published before   an older state that DDS delivered late
//                                       (another topic than MemoryTokens): wait;
//  * open == false                      the episode ended: drop the copy.
// The "after" test compares VaultState.stamp_ns (the memory host's system
// clock) with this host's clock when the copy was sent; the two events are
// causally ordered by at least one DDS hop, so clocks synchronised to within
// a millisecond are enough. A resend the memory does not need is harmless: it
// ignores repeated writes and the action expert answers from its cache.
// Bounded: at most `max_episodes` copies; the oldest sent goes first.
// Thread-safety: none; the reasoner's worker thread owns it.
#pragma once

#include <cstddef>
#include <cstdint>
#include <map>

#include "common/messages.h"

namespace lamem::reasoner {

class UnackedWrites {
 public:
  explicit UnackedWrites(size_t max_episodes = 4096) : max_episodes_(max_episodes) {}

  // `sent_ns`: system-clock nanoseconds at which `a` went out.
  void Sent(const msg::ActionTokens& a, int64_t sent_ns);
  // The tokens to send again, or nullptr. A returned copy is stamped as sent
  // at `now_ns` (a second resend needs a still newer VaultState).
  const msg::ActionTokens* OnVaultState(const msg::VaultState& v, int64_t now_ns);
  void EndEpisode(int64_t episode_id) { held_.erase(episode_id); }
  size_t size() const { return held_.size(); }

 private:
  struct Held {
    msg::ActionTokens tokens;
    int64_t sent_ns = 0;
  };
  size_t max_episodes_;
  std::map<int64_t, Held> held_;
};

}  // namespace lamem::reasoner

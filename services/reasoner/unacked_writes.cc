#include "services/reasoner/unacked_writes.h"

#include <algorithm>

namespace lamem::reasoner {

void UnackedWrites::Sent(const msg::ActionTokens& a, int64_t sent_ns) {
  auto it = held_.find(a.episode_id);
  if (it != held_.end()) {
    if (a.step < it->second.tokens.step) return;  // a late retry of an older step: keep the newer write
    it->second = {a, sent_ns};
    return;
  }
  if (held_.size() >= max_episodes_) {
    auto oldest = std::min_element(held_.begin(), held_.end(),
                                   [](const auto& x, const auto& y) { return x.second.sent_ns < y.second.sent_ns; });
    held_.erase(oldest);
  }
  held_.emplace(a.episode_id, Held{a, sent_ns});
}

const msg::ActionTokens* UnackedWrites::OnVaultState(const msg::VaultState& v, int64_t now_ns) {
  auto it = held_.find(v.episode_id);
  if (it == held_.end()) return nullptr;
  Held& h = it->second;
  if (!v.open || v.last_step >= h.tokens.step) {
    held_.erase(it);
    return nullptr;
  }
  if (v.stamp_ns <= h.sent_ns) return nullptr;  // a state from before the write went out
  h.sent_ns = now_ns;
  return &h.tokens;
}

}  // namespace lamem::reasoner

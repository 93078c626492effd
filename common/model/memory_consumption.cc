#include "common/model/memory_consumption.h"

namespace lamem {

MemoryConsumption::MemoryConsumption(const MemoryConfig& m, int n_action_queries)
    : name_(MemoryConsumerName(m.consumer)),
      use_short_(m.use_short),
      use_long_(m.use_long),
      n_short_tokens_(m.n_short_tokens),
      top_k_(m.top_k),
      n_short_latents_(m.n_short_latents),
      n_long_latents_(m.n_long_latents),
      n_action_queries_(n_action_queries) {}

ConditioningRows MemoryConsumption::CondensedRows(bool long_term) const {
  if (!VaultOn(long_term)) return {};
  const int l = long_term ? n_long_latents_ : n_short_latents_;
  return {l, l, 1};
}

ConditioningRows MemoryConsumption::RetrievedRows(bool long_term) const {
  if (!VaultOn(long_term)) return {};
  const int unit = long_term ? n_action_queries_ : n_short_tokens_;  // N_a rows per long unit, N_s per short
  return {0, top_k_ * unit, unit};
}

}  // namespace lamem

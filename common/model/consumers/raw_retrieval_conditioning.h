// lamem::RawRetrievalConditioning (memory.consumer "raw_retrieval"): Table
// 4's "Raw Retrieval Conditioning" ablation. No condenser (eq. 8 left out):
// the memory service hands on the retrieved values Z_v [k N_s x C] / Z_c
// [k N_a x C] (eq. 7, temporal order, 0 <= k <= K); S_t holds no memory
// tokens, and the action expert takes every row as an extra DiT conditioning
// token (services/action_expert/policy_memory.h).
// Immutable: thread-safe.
#pragma once

#include "common/model/memory_consumption.h"

namespace lamem {

class RawRetrievalConditioning final : public MemoryConsumption {
 public:
  RawRetrievalConditioning(const MemoryConfig& m, int n_action_queries) : MemoryConsumption(m, n_action_queries) {}
  bool Condenses() const override { return false; }
  ConditioningRows ReadRows(bool long_term) const override { return RetrievedRows(long_term); }
  bool Weaves() const override { return false; }
  ConditioningRows WovenRows(bool) const override { return {}; }
  ConditioningRows PolicyRows(bool long_term) const override { return RetrievedRows(long_term); }
};

}  // namespace lamem

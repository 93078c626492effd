// lamem::PolicySideMemory (memory.consumer "policy_side"): Table 4's
// "Policy-side Memory" ablation. The memory service condenses as the paper's
// model does (M_short, M_long, eq. 8), but S_t holds no memory tokens (eq. 9
// without them): the reasoner passes M_short / M_long on to the action
// expert, where each row is an extra DiT conditioning token
// (services/action_expert/policy_memory.h; training/lamem_ref/ablations.py).
// Immutable: thread-safe.
#pragma once

#include "common/model/memory_consumption.h"

namespace lamem {

class PolicySideMemory final : public MemoryConsumption {
 public:
  PolicySideMemory(const MemoryConfig& m, int n_action_queries) : MemoryConsumption(m, n_action_queries) {}
  bool Condenses() const override { return true; }
  ConditioningRows ReadRows(bool long_term) const override { return CondensedRows(long_term); }
  bool Weaves() const override { return false; }
  ConditioningRows WovenRows(bool) const override { return {}; }
  ConditioningRows PolicyRows(bool long_term) const override { return CondensedRows(long_term); }
};

}  // namespace lamem

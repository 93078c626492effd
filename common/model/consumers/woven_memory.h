// lamem::WovenMemory (memory.consumer "weaver", the default): the paper's
// design. The memory service condenses the top-k units of each vault into
// M_short [L_s x C] / M_long [L_l x C] (eq. 8); the weaver places them after
// BOS in S_t = [BOS; M_short + 1 b_s^T; M_long + 1 b_l^T; X_t; s_t; I; Q_action]
// (eq. 9); the action expert sees Z_action only (eq. 10).
// Immutable: thread-safe.
#pragma once

#include "common/model/memory_consumption.h"

namespace lamem {

class WovenMemory final : public MemoryConsumption {
 public:
  WovenMemory(const MemoryConfig& m, int n_action_queries) : MemoryConsumption(m, n_action_queries) {}
  bool Condenses() const override { return true; }
  ConditioningRows ReadRows(bool long_term) const override { return CondensedRows(long_term); }
  bool Weaves() const override { return true; }
  ConditioningRows WovenRows(bool long_term) const override { return CondensedRows(long_term); }
  ConditioningRows PolicyRows(bool) const override { return {}; }
};

}  // namespace lamem

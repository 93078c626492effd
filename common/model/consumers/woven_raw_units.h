// lamem::WovenRawUnits (memory.consumer "weaver_raw"): no condenser (eq. 8
// left out); the retrieved values Z_v [k N_s x C] / Z_c [k N_a x C] (eq. 7,
// 0 <= k <= K) are woven into S_t in place of M_short / M_long (eq. 9), so
// S_t grows with the vaults; the action expert sees Z_action only (eq. 10).
// docs/MODEL.md "Memory consumers" says why this variant exists.
// Immutable: thread-safe.
#pragma once

#include "common/model/memory_consumption.h"

namespace lamem {

class WovenRawUnits final : public MemoryConsumption {
 public:
  WovenRawUnits(const MemoryConfig& m, int n_action_queries) : MemoryConsumption(m, n_action_queries) {}
  bool Condenses() const override { return false; }
  ConditioningRows ReadRows(bool long_term) const override { return RetrievedRows(long_term); }
  bool Weaves() const override { return true; }
  ConditioningRows WovenRows(bool long_term) const override { return RetrievedRows(long_term); }
  ConditioningRows PolicyRows(bool) const override { return {}; }
};

}  // namespace lamem

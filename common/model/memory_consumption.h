// lamem::MemoryConsumption: where the memory read is consumed, the one
// interface behind memory.consumer (docs/MODEL.md "Memory consumers"). Every
// question the serving path asks about the consumer is a method here:
//   memory service  does Read condense (eq. 8) or hand on the retrieved units (eq. 7)?
//                   how many rows may MemoryTokens.memory_short / _long have?
//   weaver          which of those rows go into S_t after BOS (eq. 9)?
//   action expert   which rows become extra DiT conditioning tokens (ActionTokens)?
// One implementation per consumer, each in its own file (consumers/):
//   woven_memory.h               weaver        the paper's model: M_short / M_long woven into S_t
//   policy_side_memory.h         policy_side   Table 4 "Policy-side Memory"
//   raw_retrieval_conditioning.h raw_retrieval Table 4 "Raw Retrieval Conditioning"
//   woven_raw_units.h            weaver_raw    Z_v / Z_c woven in place of M (eq. 9 without eq. 8)
// Create (consumers/factory.cc) is the only code that reads memory.consumer.
// A vault switched off (use_short / use_long false) has no rows anywhere.
// Immutable once created: thread-safe.
#pragma once

#include <memory>

#include "common/model/config.h"

namespace lamem {

class MemoryConsumption {
 public:
  // The implementation for c.memory.consumer, sized from c (N_s, K, L_s,
  // L_l, N_a, use_short, use_long).
  static std::unique_ptr<const MemoryConsumption> Create(const ModelConfig& c);
  static std::unique_ptr<const MemoryConsumption> Create(const MemoryConfig& m, int n_action_queries);
  virtual ~MemoryConsumption() = default;

  // memory.consumer as config.json spells it, for error messages.
  const char* name() const { return name_; }

  // Memory service: true when Read condenses the retrieved units into
  // M_short [L_s x C] / M_long [L_l x C] (eq. 8); false when it returns the
  // retrieved values Z_v / Z_c themselves (eq. 7) and there is no condenser.
  virtual bool Condenses() const = 0;
  // Rows of MemoryTokens.memory_short (long_term false) / memory_long as the
  // memory service sends them.
  virtual ConditioningRows ReadRows(bool long_term) const = 0;

  // Weaver: true when the memory read is woven into S_t (eq. 9), whether or
  // not a vault is on.
  virtual bool Weaves() const = 0;
  // Rows the weaver places after BOS (M + 1 b^T, eq. 9); max 0 when none.
  virtual ConditioningRows WovenRows(bool long_term) const = 0;

  // Action expert: rows of ActionTokens.memory_short / memory_long, each an
  // extra DiT conditioning token (services/action_expert/policy_memory.h);
  // max 0 when the DiT sees Z_action only (eq. 10).
  virtual ConditioningRows PolicyRows(bool long_term) const = 0;

  // Derived answers, the same for every implementation.
  bool VaultOn(bool long_term) const { return long_term ? use_long_ : use_short_; }
  // This vault's rows go into S_t.
  bool WeavesVault(bool long_term) const { return Weaves() && VaultOn(long_term); }
  // The action expert takes extra conditioning tokens (and loads policy_memory.*).
  bool ToActionExpert() const { return !Weaves() && (use_short_ || use_long_); }
  // Most memory tokens in S_t.
  int NumWovenTokens() const { return WovenRows(false).max + WovenRows(true).max; }
  // Learned slot positions policy_memory.pos: short rows use slots
  // [0, PolicyRows(false).max), long rows start there.
  int PolicySlots() const { return PolicyRows(false).max + PolicyRows(true).max; }

 protected:
  MemoryConsumption(const MemoryConfig& m, int n_action_queries);
  // The condensers' outputs: exactly L_s / L_l rows (eq. 8).
  ConditioningRows CondensedRows(bool long_term) const;
  // The top-k retrieved units in temporal order: k N_s / k N_a rows,
  // 0 <= k <= K (eq. 7; k grows while a vault fills up).
  ConditioningRows RetrievedRows(bool long_term) const;

 private:
  const char* name_;
  bool use_short_, use_long_;
  int n_short_tokens_, top_k_, n_short_latents_, n_long_latents_, n_action_queries_;
};

}  // namespace lamem

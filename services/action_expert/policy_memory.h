// lamem::action_expert::PolicyMemory: the Table-4 ablations' memory
// conditioning of the DiT (training/lamem_ref/ablations.py PolicyMemory),
// used when the checkpoint's MemoryConsumption conditions the action expert
// (ToActionExpert: policy_side, raw_retrieval; common/model/memory_consumption.h).
//
// Memory rows [n x C] (policy_side: M_short, M_long of eq. 8; raw_retrieval:
// the retrieved values Z_v, Z_c of eq. 7) become extra DiT tokens
//   E = policy_memory.embed(rows) + policy_memory.pos[slot]      [n x hidden]
// short rows take slots 0.., long rows slots from the short maximum on
// (MemoryConsumption::PolicyRows(false).max), so a row keeps its slot while
// a vault fills up. The DiT adds t_emb to each and places them before the
// Z_action tokens (DiT::PredictNoise). Keys: policy_memory.embed.{weight
// [hidden x C], bias [hidden]}, policy_memory.pos [PolicySlots() x hidden].
// Not thread-safe (owns scratch); one instance per serving thread.
#pragma once

#include <memory>

#include "common/model/config.h"
#include "common/model/memory_consumption.h"
#include "common/nn/linear.h"
#include "common/nn/mat.h"

namespace lamem::action_expert {

class PolicyMemory {
 public:
  nn::Status Load(const weights::SafeTensors& st, const ModelConfig& c,
                  nn::GemmPrecision precision = nn::GemmPrecision::kF32);
  // short_rows [n_s x C], long_rows [n_l x C] (either may have 0 rows) ->
  // tokens [n_s + n_l x hidden]. Row counts are checked against the config
  // (kInvalidArgument: MemoryConsumption::PolicyRows), values for
  // finiteness (kNonFinite).
  nn::Status Tokens(const nn::Mat& short_rows, const nn::Mat& long_rows, nn::Mat* tokens);

 private:
  ModelConfig cfg_;
  std::shared_ptr<const MemoryConsumption> memory_;  // from cfg_, at Load
  int short_slots_ = 0;
  nn::Linear embed_;
  nn::Mat pos_, rows_;
};

}  // namespace lamem::action_expert

// lamem::action_expert::PolicyMemory: the Table-4 ablations' memory
// conditioning of the DiT (training/lamem_ref/ablations.py PolicyMemory),
// used when the checkpoint's memory.consumer is policy_side or raw_retrieval.
//
// Memory rows [n x C] (policy_side: M_short, M_long of eq. 8; raw_retrieval:
// the retrieved values Z_v, Z_c of eq. 7) become extra DiT tokens
//   E = policy_memory.embed(rows) + policy_memory.pos[slot]      [n x hidden]
// short rows take slots 0.., long rows slots from the short maximum on
// (ModelConfig::PolicyMemoryShortRows().max), so a row keeps its slot while
// a vault fills up. The DiT adds t_emb to each and places them before the
// Z_action tokens (DiT::PredictNoise). Keys: policy_memory.embed.{weight
// [hidden x C], bias [hidden]}, policy_memory.pos [PolicyMemorySlots() x hidden].
// Not thread-safe (owns scratch); one instance per serving thread.
#pragma once

#include "common/model/config.h"
#include "common/nn/linear.h"
#include "common/nn/mat.h"

namespace lamem::action_expert {

class PolicyMemory {
 public:
  nn::Status Load(const weights::SafeTensors& st, const ModelConfig& c,
                  nn::GemmPrecision precision = nn::GemmPrecision::kF32);
  // short_rows [n_s x C], long_rows [n_l x C] (either may have 0 rows) ->
  // tokens [n_s + n_l x hidden]. Row counts are checked against the config
  // (kInvalidArgument), values for finiteness (kNonFinite).
  nn::Status Tokens(const nn::Mat& short_rows, const nn::Mat& long_rows, nn::Mat* tokens);

 private:
  ModelConfig cfg_;
  int short_slots_ = 0;
  nn::Linear embed_;
  nn::Mat pos_, rows_;
};

}  // namespace lamem::action_expert

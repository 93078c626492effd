// lamem::action_expert::ActionExpert: Z_action -> a 16x7 action chunk.
// DDIM-samples the DiT from request-seeded noise (prng.h), with optional
// classifier-free guidance eps = eps_null + s (eps_cond - eps_null), then
// un-normalises with the dataset statistics (paper Sec. 3.5, eq. 10).
// When the checkpoint's MemoryConsumption conditions the action expert
// (ToActionExpert: the Table-4 ablations; common/model/memory_consumption.h)
// the memory rows become extra DiT tokens (policy_memory.h) in the
// conditional branch; the null branch of the guidance has none
// (training/lamem_train/sampling.py).
// Not thread-safe: one instance per serving thread.
#pragma once

#include <cstdint>
#include <memory>
#include <string>

#include "common/model/config.h"
#include "common/model/memory_consumption.h"
#include "services/action_expert/action_stats.h"
#include "services/action_expert/ddim.h"
#include "services/action_expert/dit.h"
#include "services/action_expert/policy_memory.h"

namespace lamem::action_expert {

class ActionExpert {
 public:
  nn::Status Load(const weights::SafeTensors& st, const ModelConfig& c,
                  nn::GemmPrecision precision = nn::GemmPrecision::kF32);
  // Normalised actions [horizon x action_dim]; z_action is [N_a x C].
  // cfg_scale < 0 uses the config's value; 1 disables guidance.
  nn::Status Sample(const nn::Mat& z_action, uint64_t seed, nn::Mat* actions, float cfg_scale = -1.f);
  // The same with the policy-side memory rows m_short / m_long ([n x C],
  // either may have 0 rows; MemoryConsumption::PolicyRows says how many).
  // When the memory is woven into S_t both must have 0 rows.
  nn::Status Sample(const nn::Mat& z_action, const nn::Mat& m_short, const nn::Mat& m_long, uint64_t seed,
                    nn::Mat* actions, float cfg_scale = -1.f);
  DiT& dit() { return dit_; }
  const DdimSchedule& schedule() const { return ddim_; }

 private:
  ModelConfig cfg_;
  std::shared_ptr<const MemoryConsumption> memory_;  // from cfg_, at Load
  DiT dit_;
  PolicyMemory policy_memory_;  // loaded only when memory_->ToActionExpert()
  DdimSchedule ddim_;
  nn::Mat cond_, eps_, extra_, no_rows_;
};

}  // namespace lamem::action_expert

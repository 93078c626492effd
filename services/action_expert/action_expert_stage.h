// ActionExpertStage: the lamem-action-expert service's logic over the same
// ActionExpert the model library (lamem/model.h) runs.
//
// ActionTokens (Z_action, seed, and the memory rows memory_short / memory_long
// when the checkpoint's MemoryConsumption conditions the action expert) ->
// ActionChunk [H x 7]: validates the tokens (common/model/memory_conditioning.h
// for the memory rows), DDIM-samples from noise seeded by the request's seed, un-normalises with
// the checkpoint's dataset statistics, and marks the chunk's representation
// (delta or absolute) from the checkpoint's action_space. Stateless apart from a cache that
// answers a repeated (episode, step) with the first chunk.
// Thread-safety: none; one worker thread per instance.
#pragma once

#include <memory>

#include "common/messages.h"
#include "common/model/checkpoint.h"
#include "common/model/memory_consumption.h"
#include "common/service/step_cache.h"
#include "common/status.h"
#include "services/action_expert/action_expert.h"
#include "services/action_expert/action_stats.h"

namespace lamem::action_expert {

class ActionExpertStage {
 public:
  static Status Create(const weights::Checkpoint& ckpt, std::unique_ptr<ActionExpertStage>* out);
  Status Process(const msg::ActionTokens& tokens, msg::ActionChunk* out);
  void EndEpisode(int64_t episode_id) { replies_.Erase(episode_id); }
  Status Warmup();  // one untimed DDIM sample (see EncoderStage::Warmup)

 private:
  ModelConfig config_;
  std::shared_ptr<const MemoryConsumption> memory_;  // from config_, at Create
  ActionExpert expert_;
  ActionStats stats_;
  service::StepCache<msg::ActionChunk> replies_{4};
  nn::Mat z_, m_short_, m_long_, actions_;
};

}  // namespace lamem::action_expert

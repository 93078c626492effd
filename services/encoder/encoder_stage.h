// EncoderStage: the lamem-encoder service's logic (the model work is
// ObservationEncoder's, shared with the model library, lamem/model.h).
//
// Observation -> EncodedObservation (X_t, I, s_t): the ObservationEncoder's
// matrices (validation, state check, decoding, per-episode prompt cache:
// observation_encoder.h) as wire tensors. A repeated (episode, step) is
// answered with the first result. Thread-safety: none; one worker thread.
#pragma once

#include <memory>

#include "common/messages.h"
#include "common/model/checkpoint.h"
#include "common/service/step_cache.h"
#include "common/status.h"
#include "services/encoder/observation_encoder.h"

namespace lamem::encoder {

class EncoderStage {
 public:
  static Status Create(const weights::Checkpoint& ckpt, std::unique_ptr<EncoderStage>* out);
  Status Process(const msg::Observation& obs, msg::EncodedObservation* out);
  // One untimed forward so the first real step does not pay for oneDNN
  // primitive creation and first-touch page faults.
  Status Warmup() { return encoder_.Warmup(); }
  void EndEpisode(int64_t episode_id);

 private:
  ObservationEncoder encoder_;
  service::StepCache<msg::EncodedObservation> replies_{4};
};

}  // namespace lamem::encoder

// EncoderStage: the encoder service's logic, shared by the lamem-encoder
// executable and the in-process policy.
//
// Observation -> EncodedObservation (X_t, I, s_t): validates the message
// (common/validate.h), checks the state against the checkpoint's (S values
// when it declares a state, else ignored; state_projector.h), decodes
// PNG/JPEG (only after their header's dims passed the raw image's limit) or
// takes raw RGB8, runs the Encoder and the StateProjector, and
// caches the tokenised instruction per episode (re-tokenised only when the
// instruction changes). A repeated (episode, step) is answered with the
// first result. Thread-safety: none; one worker thread.
#pragma once

#include <map>
#include <memory>
#include <string>

#include "common/messages.h"
#include "common/weights/checkpoint.h"
#include "common/service/step_cache.h"
#include "common/status.h"
#include "services/encoder/encoder.h"
#include "services/encoder/state_projector.h"

namespace lamem::encoder {

class EncoderStage {
 public:
  static Status Create(const weights::Checkpoint& ckpt, std::unique_ptr<EncoderStage>* out);
  Status Process(const msg::Observation& obs, msg::EncodedObservation* out);
  // One untimed forward so the first real step does not pay for oneDNN
  // primitive creation and first-touch page faults.
  Status Warmup();
  void EndEpisode(int64_t episode_id);

 private:
  struct Prompt {
    std::string instruction;
    nn::Mat embeddings;  // I [n x C]
  };
  ModelConfig config_;
  Encoder encoder_;
  StateProjector state_;
  std::map<int64_t, Prompt> prompts_;
  service::StepCache<msg::EncodedObservation> replies_{4};
  std::vector<uint8_t> decoded_;
  nn::Mat x_, s_;
};

}  // namespace lamem::encoder

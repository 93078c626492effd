// ObservationEncoder: one Observation -> X_t, I, s_t (paper Sec. 3.3; s_t:
// docs/MODEL.md "State token"), the encoder's model work without any wire
// tensors. Shared by EncoderStage (the lamem-encoder service) and the model
// library (lamem/model.h), so both compute a step the same way.
//
// Encode validates the message (common/validate.h), checks the state against
// the checkpoint's first (S values when it declares a state, else ignored;
// state_projector.h), decodes PNG/JPEG or takes raw RGB8, runs the Encoder
// and the StateProjector, and caches the tokenised instruction per episode
// (re-tokenised only when the instruction changes). The returned matrices
// are owned by this object and valid until the next call.
// Thread-safety: none; one caller thread.
#pragma once

#include <map>
#include <string>
#include <vector>

#include "common/messages.h"
#include "common/status.h"
#include "common/model/checkpoint.h"
#include "services/encoder/encoder.h"
#include "services/encoder/state_projector.h"

namespace lamem::encoder {

struct EncodedViews {
  const nn::Mat* visual = nullptr;       // X_t [N_i x C]
  const nn::Mat* instruction = nullptr;  // I [n x C], BOS in row 0
  const nn::Mat* state = nullptr;        // s_t [1 x C], or [0 x C] without a declared state
};

class ObservationEncoder {
 public:
  Status Load(const weights::Checkpoint& ckpt);
  Status Encode(const msg::Observation& obs, EncodedViews* out);
  // One untimed forward so the first real step does not pay for oneDNN
  // primitive creation and first-touch page faults.
  Status Warmup();
  void EndEpisode(int64_t episode_id) { prompts_.erase(episode_id); }

 private:
  struct Prompt {
    std::string instruction;
    nn::Mat embeddings;  // I [n x C]
  };
  ModelConfig config_;
  Encoder encoder_;
  StateProjector state_;
  std::map<int64_t, Prompt> prompts_;
  std::vector<uint8_t> decoded_;
  nn::Mat x_, s_;
};

}  // namespace lamem::encoder

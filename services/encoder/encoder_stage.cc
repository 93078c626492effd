#include "services/encoder/encoder_stage.h"

#include "common/service/tensor_mat.h"
#include "common/validate.h"

namespace lamem::encoder {

Status EncoderStage::Create(const weights::Checkpoint& ckpt, std::unique_ptr<EncoderStage>* out) {
  auto s = std::unique_ptr<EncoderStage>(new EncoderStage());
  LAMEM_RETURN_IF_ERROR(s->encoder_.Load(ckpt));
  *out = std::move(s);
  return Status::Ok();
}

void EncoderStage::EndEpisode(int64_t episode_id) {
  encoder_.EndEpisode(episode_id);
  replies_.Erase(episode_id);
}

Status EncoderStage::Process(const msg::Observation& obs, msg::EncodedObservation* out) {
  LAMEM_RETURN_IF_ERROR(ValidateObservation(obs));
  if (auto cached = replies_.Find(obs.episode_id, obs.step)) {
    *out = std::move(*cached);
    return Status::Ok();
  }
  EncodedViews v;
  LAMEM_RETURN_IF_ERROR(encoder_.Encode(obs, &v));
  out->episode_id = obs.episode_id;
  out->step = obs.step;
  out->stamp_ns = obs.stamp_ns;
  out->seed = obs.seed;
  out->visual_tokens = service::MatToTensor(*v.visual);
  out->instruction_tokens = service::MatToTensor(*v.instruction);
  out->state_tokens = service::MatToTensor(*v.state);
  replies_.Put(obs.episode_id, obs.step, *out);
  return Status::Ok();
}

}  // namespace lamem::encoder

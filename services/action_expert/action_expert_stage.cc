#include "services/action_expert/action_expert_stage.h"

#include "common/model/memory_conditioning.h"
#include "common/service/tensor_mat.h"
#include "common/validate.h"

namespace lamem::action_expert {

namespace {
// A validated memory tensor -> [n x C] rows; an empty one (any shape) -> [0 x C].
void MemoryRows(const Tensor& t, nn::Mat* out) {
  if (t.data.empty()) {
    out->Resize(0, out->cols());
    return;
  }
  service::TensorToMat(t, out);
}
}  // namespace

Status ActionExpertStage::Create(const weights::Checkpoint& ckpt, std::unique_ptr<ActionExpertStage>* out) {
  auto s = std::unique_ptr<ActionExpertStage>(new ActionExpertStage());
  s->config_ = ckpt.config;
  s->memory_ = MemoryConsumption::Create(ckpt.config);
  s->m_short_.Resize(0, ckpt.config.llm.hidden);
  s->m_long_.Resize(0, ckpt.config.llm.hidden);
  LAMEM_RETURN_IF_ERROR(s->expert_.Load(*ckpt.weights, ckpt.config));
  LAMEM_RETURN_IF_ERROR(LoadActionStats(ckpt.statistics_path, "", ckpt.config.action_expert.action_dim,
                                        &s->stats_));
  *out = std::move(s);
  return Status::Ok();
}

Status ActionExpertStage::Warmup() {
  nn::Mat z(config_.llm.n_action_queries, config_.llm.hidden);
  // The most memory rows the checkpoint can send (none under the weaver).
  nn::Mat ms(memory_->PolicyRows(false).max, config_.llm.hidden),
      ml(memory_->PolicyRows(true).max, config_.llm.hidden);
  return expert_.Sample(z, ms, ml, 0, &actions_);
}

Status ActionExpertStage::Process(const msg::ActionTokens& t, msg::ActionChunk* out) {
  LAMEM_RETURN_IF_ERROR(ValidateEpisodeStep(t.episode_id, t.step));
  TensorSpec spec;
  spec.dims = {config_.llm.n_action_queries, config_.llm.hidden};
  LAMEM_RETURN_IF_ERROR(ValidateTensor(t.action_tokens, spec, "action_tokens"));
  LAMEM_RETURN_IF_ERROR(
      ValidateMemoryConditioning(*memory_, config_.llm.hidden, t.memory_short, false, "memory_short"));
  LAMEM_RETURN_IF_ERROR(ValidateMemoryConditioning(*memory_, config_.llm.hidden, t.memory_long, true, "memory_long"));
  if (auto cached = replies_.Find(t.episode_id, t.step)) {
    *out = std::move(*cached);
    return Status::Ok();
  }
  service::TensorToMat(t.action_tokens, &z_);
  // The memory consumption's rows for the DiT (the Table-4 ablations); [0 x C]
  // when the memory is woven into S_t.
  MemoryRows(t.memory_short, &m_short_);
  MemoryRows(t.memory_long, &m_long_);
  LAMEM_RETURN_IF_ERROR(expert_.Sample(z_, m_short_, m_long_, static_cast<uint64_t>(t.seed), &actions_));
  Unnormalize(stats_, &actions_);
  out->episode_id = t.episode_id;
  out->step = t.step;
  out->stamp_ns = t.stamp_ns;
  out->actions = service::MatToTensor(actions_);
  // The robot reads the rows as the checkpoint was trained to write them.
  out->representation = static_cast<uint8_t>(config_.action_space.representation == ActionRepresentation::kAbsolute
                                                 ? msg::ActionRepresentation::kAbsolute
                                                 : msg::ActionRepresentation::kDelta);
  replies_.Put(t.episode_id, t.step, *out);
  return Status::Ok();
}

}  // namespace lamem::action_expert

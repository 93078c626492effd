#include "services/action_expert/action_expert.h"

#include <cmath>

#include "services/action_expert/prng.h"

namespace lamem::action_expert {

nn::Status ActionExpert::Load(const weights::SafeTensors& st, const ModelConfig& c, nn::GemmPrecision precision) {
  cfg_ = c;
  memory_ = MemoryConsumption::Create(c);
  LAMEM_RETURN_IF_ERROR(dit_.Load(st, "action_expert", c, precision));
  if (memory_->ToActionExpert()) LAMEM_RETURN_IF_ERROR(policy_memory_.Load(st, c, precision));
  no_rows_.Resize(0, c.llm.hidden);
  return ddim_.Init(c.action_expert.train_steps, c.action_expert.inference_steps);
}

nn::Status ActionExpert::Sample(const nn::Mat& z, uint64_t seed, nn::Mat* x, float cfg_scale) {
  return Sample(z, no_rows_, no_rows_, seed, x, cfg_scale);
}

nn::Status ActionExpert::Sample(const nn::Mat& z, const nn::Mat& m_short, const nn::Mat& m_long, uint64_t seed,
                                nn::Mat* x, float cfg_scale) {
  if (z.rows() != cfg_.llm.n_action_queries || z.cols() != cfg_.llm.hidden)
    return nn::InvalidArgumentError("action expert: Z_action must be [" + std::to_string(cfg_.llm.n_action_queries) +
                                    " x " + std::to_string(cfg_.llm.hidden) + "]");
  for (size_t i = 0; i < z.size(); ++i)
    if (!std::isfinite(z.data()[i])) return nn::Status(ErrorCode::kNonFinite, "action expert: Z_action not finite");
  const nn::Mat* extra = nullptr;
  if (memory_->ToActionExpert()) {
    // The extra tokens do not depend on the diffusion step: embedded once.
    LAMEM_RETURN_IF_ERROR(policy_memory_.Tokens(m_short, m_long, &extra_));
    extra = &extra_;
  } else if (m_short.rows() || m_long.rows()) {
    return nn::InvalidArgumentError(std::string("action expert: memory rows given but memory.consumer is ") +
                                    memory_->name() + (memory_->Weaves() ? "" : " with both vaults off"));
  }
  const float s = cfg_scale < 0 ? cfg_.action_expert.cfg_scale : cfg_scale;
  dit_.EmbedCondition(z, &cond_);
  x->Resize(dit_.horizon(), dit_.action_dim());
  GaussianNoise(seed, x->size(), x->data());
  const auto& ts = ddim_.timesteps();
  for (size_t i = 0; i < ts.size(); ++i) {
    if (s != 1.f)
      dit_.PredictNoiseGuided(*x, ts[i], cond_, s, &eps_, extra);
    else
      dit_.PredictNoise(*x, ts[i], cond_, &eps_, extra);
    ddim_.Step(static_cast<int>(i), eps_, x);
  }
  return nn::Status::Ok();
}

}  // namespace lamem::action_expert

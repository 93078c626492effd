#include "services/action_expert/action_expert.h"

#include <cmath>

#include "services/action_expert/prng.h"

namespace lamem::action_expert {

nn::Status ActionExpert::Load(const weights::SafeTensors& st, const ModelConfig& c, nn::GemmPrecision precision) {
  cfg_ = c;
  LAMEM_RETURN_IF_ERROR(dit_.Load(st, "action_expert", c, precision));
  return ddim_.Init(c.action_expert.train_steps, c.action_expert.inference_steps);
}

nn::Status ActionExpert::Sample(const nn::Mat& z, uint64_t seed, nn::Mat* x, float cfg_scale) {
  if (z.rows() != cfg_.llm.n_action_queries || z.cols() != cfg_.llm.hidden)
    return nn::InvalidArgumentError("action expert: Z_action must be [" + std::to_string(cfg_.llm.n_action_queries) +
                                    " x " + std::to_string(cfg_.llm.hidden) + "]");
  for (size_t i = 0; i < z.size(); ++i)
    if (!std::isfinite(z.data()[i])) return nn::Status(ErrorCode::kNonFinite, "action expert: Z_action not finite");
  const float s = cfg_scale < 0 ? cfg_.action_expert.cfg_scale : cfg_scale;
  dit_.EmbedCondition(z, &cond_);
  x->Resize(dit_.horizon(), dit_.action_dim());
  GaussianNoise(seed, x->size(), x->data());
  const auto& ts = ddim_.timesteps();
  for (size_t i = 0; i < ts.size(); ++i) {
    if (s != 1.f)
      dit_.PredictNoiseGuided(*x, ts[i], cond_, s, &eps_);
    else
      dit_.PredictNoise(*x, ts[i], cond_, &eps_);
    ddim_.Step(static_cast<int>(i), eps_, x);
  }
  return nn::Status::Ok();
}

}  // namespace lamem::action_expert

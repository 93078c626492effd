#include "services/tabletop/expert_policy.h"

#include <cmath>

#include "services/tabletop/rng.h"

namespace lamem::tabletop {

void ExpertPolicy::Reset(const TabletopEnv* env, uint64_t expert_seed) {
  env_ = env;
  expert_ = Expert({.seed = expert_seed});
  handoff_step_ = -1;
}

void ExpertPolicy::SendControl(int64_t episode_id, msg::EpisodeCommand command, int64_t seed,
                               const std::string& instruction) {
  if (through_) through_->SendControl(episode_id, command, seed, instruction);
}

bool ExpertPolicy::Query(const msg::Observation& obs, robot::StepRecord* out, std::vector<msg::ServiceError>* errors) {
  if (!env_) return false;
  out->step = obs.step;
  last_through_ = false;
  if (through_) {
    if (!through_->Query(obs, out, errors)) return false;
    const Tensor& a = out->chunk.actions;
    bool ok = a.dtype == DType::kF32 && a.shape.size() == 2 && a.shape[1] == 7 && a.ConsistentSize();
    for (size_t i = 0; ok && i < a.NumElements(); ++i) ok = std::isfinite(a.f32()[i]);
    if (!ok) {
      msg::ServiceError e;
      e.episode_id = obs.episode_id;
      e.step = obs.step;
      e.stage = "expert_replay";
      e.code = static_cast<int32_t>(ErrorCode::kInvalidArgument);
      e.message = "pipeline chunk is not a finite [H x 7] float32: " + a.ShapeString();
      if (errors) errors->push_back(e);
      return false;
    }
  } else {
    out->chunk.episode_id = obs.episode_id;
    out->chunk.step = obs.step;
    out->chunk.stamp_ns = obs.stamp_ns;
  }
  if (through_ && handoff_ && handoff_step_ < 0 && !env_->in_intro() && env_->task().DecisionAhead(env_->world())) {
    handoff_step_ = obs.step;
  }
  // Before the handoff the expert drives alone; after it the policy does,
  // unless a share was set (then the draw decides, as without a handoff).
  const bool handed_over = handoff_step_ >= 0;
  const double share = share_.value_or(handed_over ? 0.0 : 1.0);
  const bool expert_only = handoff_ && !handed_over;
  if (through_ && !expert_only && share < 1.0 &&
      Rng(share_seed_, static_cast<uint64_t>(obs.step)).Uniform() >= share) {
    last_through_ = true;  // keep the pipeline's chunk
    return true;
  }
  const auto plan = expert_.Plan(*env_, horizon_);
  out->chunk.actions = Tensor::F32({static_cast<uint32_t>(plan.size()), 7u}, plan.front().data());
  out->chunk.representation = static_cast<uint8_t>(msg::ActionRepresentation::kDelta);  // the expert plans deltas
  return true;
}

}  // namespace lamem::tabletop

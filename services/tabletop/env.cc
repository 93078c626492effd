#include "services/tabletop/env.h"

#include "services/tabletop/renderer.h"

namespace lamem::tabletop {

Status TabletopEnv::Create(const std::string& task, uint64_t seed, const EnvOptions& options,
                           std::unique_ptr<TabletopEnv>* out) {
  std::unique_ptr<TabletopEnv> env(new TabletopEnv());
  env->task_ = MakeTask(task);
  if (!env->task_) {
    std::string names;
    for (const auto& n : TaskNames()) names += (names.empty() ? "" : ", ") + n;
    return {ErrorCode::kInvalidArgument, "unknown task '" + task + "' (tasks: " + names + ")"};
  }
  env->seed_ = seed;
  Rng layout(seed, kLayoutStream);
  Rng answer(options.answer_seed >= 0 ? static_cast<uint64_t>(options.answer_seed) : seed, kAnswerStream);
  RandomiseLighting(layout, &env->world_);
  env->world_.gripper.x = layout.Uniform(-0.05f, 0.05f);
  env->world_.gripper.y = layout.Uniform(-0.2f, -0.15f);
  env->world_.gripper.z = layout.Uniform(0.18f, 0.22f);
  if (!env->task_->Setup(layout, answer, &env->world_)) {
    return {ErrorCode::kInternal, "task " + task + ": no free layout for seed " + std::to_string(seed)};
  }
  env->EnterStep();
  *out = std::move(env);
  return Status::Ok();
}

TabletopEnv::TabletopEnv(const TabletopEnv& o)
    : task_(o.task_->Clone()), world_(o.world_), outcome_(o.outcome_), steps_(o.steps_), seed_(o.seed_) {}

void TabletopEnv::EnterStep() {
  world_.arm_frozen = in_intro();
  if (in_intro()) task_->Intro(steps_, &world_);
}

cv::Mat TabletopEnv::Render(int size) const { return tabletop::Render(world_, size); }

std::vector<float> TabletopEnv::State() const {
  const Gripper& g = world_.gripper;
  return {g.x, g.y, g.z, FingerSpacing(world_)};
}

Status TabletopEnv::Apply(const float action[7]) {
  LAMEM_RETURN_IF_ERROR(ValidateAction(action));
  if (Done()) return {ErrorCode::kOutOfRange, "episode is over (" + std::to_string(steps_) + " steps)"};
  const bool intro = in_intro();
  StepEvents ev = ApplyAction(action, &world_);
  if (!intro) outcome_ = task_->Update(world_, ev);
  ++steps_;
  EnterStep();
  return Status::Ok();
}

Status TabletopEnv::Settle(const float action[7]) {
  LAMEM_RETURN_IF_ERROR(ValidateAction(action));
  if (!Success()) return {ErrorCode::kOutOfRange, "settle: the episode has not succeeded (" + std::to_string(steps_) + " steps)"};
  ApplyAction(action, &world_);
  ++steps_;
  return Status::Ok();
}

}  // namespace lamem::tabletop

#include "services/tabletop/on_policy.h"

#include "services/tabletop/expert.h"
#include "services/tabletop/expert_policy.h"

namespace lamem::tabletop {

OnPolicyResult RecordOnPolicy(TabletopEnv& env, robot::Policy& model, const OnPolicyOptions& o) {
  OnPolicyResult r;
  DemoEpisode& e = r.episode;
  e.task = env.Task();
  e.instruction = env.Instruction();
  e.seed = env.seed();
  e.expert_seed = o.expert_seed;
  e.image_size = o.image_size;
  e.horizon = o.horizon;

  // The executed chunks: the model's, or the expert's with probability
  // expert_share (every observation still goes through the model, so its
  // memory sees the whole episode).
  ExpertPolicy mixed(o.horizon, &model);
  mixed.Reset(&env, o.expert_seed);
  mixed.SetExpertShare(o.expert_share, o.expert_seed ^ 0x64616767ull);
  mixed.SetHandoff(o.handoff);
  const Expert labeller({.seed = o.expert_seed});

  robot::RobotClientConfig cfg;
  cfg.image_size = o.image_size;
  cfg.ensemble = true;  // one action per query: each step gets its own label
  cfg.ensemble_chunks = o.ensemble_chunks;
  robot::EpisodeHooks hooks;
  DemoStep pending;
  bool have_pending = false;
  hooks.before_step = [&](int32_t) {
    pending = DescribeStep(env, o.image_size);
    pending.chunk = labeller.Plan(env, o.horizon);
    have_pending = true;
  };
  hooks.after_step = [&](int32_t, const cv::Mat&, const std::vector<robot::Action>& executed) {
    if (!have_pending || executed.empty()) return;  // nothing ran for this query: no label
    r.model_queries += mixed.last_was_through();
    pending.action = executed.front();
    e.steps.push_back(std::move(pending));
    have_pending = false;
  };
  robot::EpisodeResult run =
      robot::RunEpisode(mixed, cfg, o.episode_id, env, o.policy_seed, env.task().budget(), hooks);
  r.errors = std::move(run.errors);
  e.success = env.Success();
  return r;
}

}  // namespace lamem::tabletop

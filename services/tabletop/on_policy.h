// On-policy demonstrations (DAgger, Ross et al. 2011): a model drives the
// episode, the scripted expert labels every state it visits.
//
// Why: the expert's own demonstrations only show states on the expert's
// path. A model that is a few centimetres off (models trained on expert data
// alone hovered 2-5 cm from their block, closed the gripper on nothing and
// never saw what to do next) leaves that path at once and meets states no demonstration
// covers. Recording the model's rollouts with, at each step, the chunk the
// expert would execute from there (Expert::Plan on a copy of the world) adds
// exactly those states, with the corrective actions as targets.
//
// Each step holds what RecordExpert's hold (DescribeStep: image, state,
// objects, pixels, observation_state), `action` = the action actually
// executed, as the delta the environment applied (the model's, converted
// from absolute targets when its checkpoint writes those, or the expert's
// where the expert share picked it) and `chunk` = the expert's 16-step plan
// of deltas from that state. Episode.success is the rollout's
// outcome. Execution is CogACT's ensemble, one action per query, as in
// lamem-eval. Not thread-safe; one episode at a time per policy.
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include "services/robot/robot_client.h"
#include "services/tabletop/env.h"
#include "services/tabletop/recorder.h"

namespace lamem::tabletop {

struct OnPolicyOptions {
  int64_t episode_id = 1;     // the id the policy sees (unique per policy instance)
  uint64_t expert_seed = 0;   // the expert's noise seed (labels and mixed-in steps)
  int64_t policy_seed = 0;    // the model's sampling seed (robot::StepSeed per query)
  int image_size = 112;
  int horizon = 16;
  double expert_share = 0.0;  // DAgger's beta: probability a query executes the expert's plan
  // The expert alone drives until the task's memory decision is ahead (as
  // lamem-eval --handoff), the share applies from then on: the episodes show
  // what comes after the decision (in cue, the carry and the release over
  // the chosen bowl) from the model's own states.
  bool handoff = false;
  int ensemble_chunks = robot::RobotClientConfig{}.ensemble_chunks;  // execution, as at evaluation
};

struct OnPolicyResult {
  DemoEpisode episode;
  int model_queries = 0;      // queries whose chunk came from the model
  std::vector<msg::ServiceError> errors;  // what the policy reported (the episode stops at the first)
};

OnPolicyResult RecordOnPolicy(TabletopEnv& env, robot::Policy& model, const OnPolicyOptions& options);

}  // namespace lamem::tabletop

// ExpertPolicy: a robot::Policy whose chunks are the scripted expert's plan
// (Expert::Plan, 16 x 7) for the environment's true state at each query.
//
// Two uses:
//  - alone: the evaluator's ceiling (the same RunEpisode, ensembling and
//    execution as any model, so the bound is comparable);
//  - `through` a real policy (RobotClient over DDS, or InProcessPolicy): each
//    Observation is first sent through it, so every service encodes,
//    remembers, reasons and denoises that step and must answer; the
//    pipeline's chunk (checked to be [H x 7] float32 and finite) is then
//    replaced by the expert's plan. This is the "replay the expert's actions
//    through the pipeline" check: the outcome must equal the expert's own,
//    which shows the evaluator's observation/chunk/execute plumbing adds
//    nothing and drops nothing. It does not test the model's actions.
//  - `through` with an expert share below 1 (SetExpertShare): each query
//    keeps the pipeline's own chunk unless a seeded draw falls below the
//    share; the on-policy recorder (on_policy.h) uses it to mix the expert
//    into the model's rollouts (DAgger's beta).
//  - `through` with a handoff (SetHandoff; lamem-eval --handoff,
//    lamem-record --handoff): the
//    expert's plan is executed until the task's memory decision is ahead
//    (Task::DecisionAhead, outside the intro), the `through` policy's chunks
//    from then to the end. In cue the expert picks the block up and the
//    policy chooses the bowl: its memory decision is scored closed loop
//    even while it cannot yet grasp. The policy still sees every step, so
//    its vaults hold the whole episode, built from its own outputs on the
//    expert's path (as in training). With CogACT's ensemble the first few
//    actions after the handoff still average in the expert's last chunks.
// The expert's chunks are deltas (ActionChunk.representation 0); a kept
// pipeline chunk keeps its own representation (RunEpisode converts absolute
// targets and restarts the ensemble when the representation switches, so a
// checkpoint with absolute actions never averages with the expert's deltas).
// Not thread-safe; one episode at a time (Reset before each).
#pragma once

#include <optional>

#include "services/robot/robot_client.h"
#include "services/tabletop/env.h"
#include "services/tabletop/expert.h"

namespace lamem::tabletop {

class ExpertPolicy : public robot::Policy {
 public:
  explicit ExpertPolicy(int horizon = 16, robot::Policy* through = nullptr) : horizon_(horizon), through_(through) {}
  // The environment the next episode runs on, and the expert's noise seed.
  void Reset(const TabletopEnv* env, uint64_t expert_seed);
  // The probability that a query executes the expert's plan rather than the
  // `through` policy's chunk (needs `through`; unset: 1, or 0 after a
  // handoff). The draw for query t is a pure function of (seed, t).
  void SetExpertShare(double share, uint64_t seed) {
    share_ = share;
    share_seed_ = seed;
  }
  // Hands the episode over to the `through` policy once the decision is
  // ahead (needs `through`): the expert alone drives before it, whatever
  // the share; after it the share, if set, still mixes the expert in (the
  // on-policy recorder's handoff), else the `through` policy drives alone.
  void SetHandoff(bool on) { handoff_ = on; }
  // The step of the first query the `through` policy drove after a
  // handoff; -1 before (Reset clears it).
  int32_t handoff_step() const { return handoff_step_; }
  // Whether the last query executed the `through` policy's chunk.
  bool last_was_through() const { return last_through_; }

  bool Query(const msg::Observation& obs, robot::StepRecord* out, std::vector<msg::ServiceError>* errors) override;
  void SendControl(int64_t episode_id, msg::EpisodeCommand command, int64_t seed,
                   const std::string& instruction) override;

 private:
  int horizon_;
  robot::Policy* through_;
  const TabletopEnv* env_ = nullptr;
  Expert expert_;
  std::optional<double> share_;
  uint64_t share_seed_ = 0;
  bool last_through_ = false;
  bool handoff_ = false;
  int32_t handoff_step_ = -1;
};

}  // namespace lamem::tabletop

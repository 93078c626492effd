// TabletopEnv: one episode of one benchmark task as a robot::Environment
// (what RunEpisode drives). Owns the World and the Task; Apply() validates
// the action, plays the task's intro (arm frozen) or applies the kinematics
// (kinematics.h), then updates the task's outcome; the episode is Done on
// success, failure or when the task's step budget is spent. Settle() moves
// the arm on after a success without changing the outcome.
// Copyable (the expert plans on copies). Not thread-safe.
#pragma once

#include <memory>
#include <string>

#include "services/robot/environment.h"
#include "services/tabletop/task.h"
#include "services/tabletop/world.h"

namespace lamem::tabletop {

struct EnvOptions {
  // The hidden answer's seed (which cup, which bowl, where the block starts);
  // by default the episode seed. Tests vary it with the layout fixed.
  int64_t answer_seed = -1;
};

class TabletopEnv : public robot::Environment {
 public:
  // Unknown task names and unplaceable layouts are errors.
  static Status Create(const std::string& task, uint64_t seed, const EnvOptions& options,
                       std::unique_ptr<TabletopEnv>* out);
  TabletopEnv(const TabletopEnv& other);
  TabletopEnv& operator=(const TabletopEnv&) = delete;

  std::string Task() const override { return task_->name(); }
  std::string Instruction() const override { return task_->instruction(); }
  cv::Mat Render(int size) const override;
  // [fingertip x, y, z, gripper_width] (m): gripper_width = FingerSpacing
  // (world.h), the spacing the renderer draws.
  std::vector<float> State() const override;
  Status Apply(const float action[7]) override;
  // After a success only: moves the arm by the kinematics with the outcome
  // kept (the task is not asked again). What a recorder uses to show what
  // follows the goal (lamem-record --settle); a policy never sees it.
  Status Settle(const float action[7]);
  bool Success() const override { return outcome_ == Outcome::kSuccess; }
  bool Done() const override { return outcome_ != Outcome::kRunning || steps_ >= task_->budget(); }

  // Kinematics and task logic only (no rendering): what the 200-seed expert
  // test and the planner use.
  const World& world() const { return world_; }
  const tabletop::Task& task() const { return *task_; }
  Outcome outcome() const { return outcome_; }
  int steps() const { return steps_; }
  bool in_intro() const { return steps_ < task_->intro_steps(); }
  uint64_t seed() const { return seed_; }

 private:
  TabletopEnv() = default;
  void EnterStep();  // sets up the intro frame for the coming step

  std::unique_ptr<tabletop::Task> task_;
  World world_;
  Outcome outcome_ = Outcome::kRunning;
  int steps_ = 0;
  uint64_t seed_ = 0;
};

}  // namespace lamem::tabletop

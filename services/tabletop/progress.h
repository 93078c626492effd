// EpisodeProgress: partial credit for a policy that does not yet succeed.
// Success is all-or-nothing; while every trained model is at 0, two numbers
// say whether it is heading the right way: how close the fingertip came
// (horizontally) to the object of the task's first subgoal, and whether that
// object was ever in the gripper. The first subgoal is what the scripted
// expert names first after the intro (Task::NextGoal): the block to pick
// (pick_place, stack, restore, cue), the cup to lift (hidden) or the button
// to press (sequence, count; nothing is grasped there).
// For the tasks whose memory decision is between look-alikes (cue's bowls,
// hidden's cups: Task::look_alikes) it also reads off the decision itself,
// closed loop and whatever the grasp: the first look-alike the fingertip
// comes down on (inside its footprint, and below its top or, holding
// something, at most kChooseHeight above it) once the decision is ahead
// (Task::DecisionAhead; in cue, with the block in the hand), or, if the
// episode's outcome is settled first (the block dropped into a bowl from
// higher up), the look-alike nearest the fingertip then.
// Observe() after every executed step; a value type, not thread-safe.
#pragma once

#include "services/tabletop/env.h"

namespace lamem::tabletop {

class EpisodeProgress {
 public:
  // Call once per executed action (and once before the first).
  void Observe(const TabletopEnv& env);

  int goal_object() const { return goal_; }  // -1 until the expert names one
  bool graspable_goal() const { return graspable_; }
  // Smallest horizontal fingertip distance to the goal object seen, in cm
  // (-1 if no goal was named).
  double reach_cm() const { return goal_ < 0 ? -1.0 : reach_m_ * 100.0; }
  bool grasped_goal() const { return grasped_; }
  // The distance when the goal was named (what an arm that never moves keeps).
  double start_cm() const { return goal_ < 0 ? -1.0 : start_m_ * 100.0; }
  // The look-alike chosen (an object index), -1 while none was; whether it
  // is the one the task wants. has_decision(): the task has look-alikes.
  bool has_decision() const { return answer_ >= 0; }
  int chosen() const { return chosen_; }
  bool chose_right() const { return chosen_ >= 0 && chosen_ == answer_; }

  static constexpr float kChooseHeight = 0.03f;  // metres above the look-alike's top, holding something

 private:
  int goal_ = -1;
  bool graspable_ = false;
  double reach_m_ = 1e9;
  double start_m_ = -1;
  bool grasped_ = false;
  int answer_ = -1;
  int chosen_ = -1;
};

}  // namespace lamem::tabletop

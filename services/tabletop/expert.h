// Expert: the scripted expert that solves every task from the true state.
// It asks the task for its next subgoal (Task::NextGoal: pick, place, press,
// lift, home) and turns it into one 7-DoF action: a proportional move
// towards the subgoal's waypoint, clamped to kSpeed per axis, approaching it
// along a cone (lower the nearer, at most kTravelZ between places), closing
// once the fingers are within half the grasp reach of an object's middle,
// opening over a support once the held object is within half its radius of
// the centre (at most 1.5 cm), plus Gaussian noise on translation (sigma
// `noise`). droll, dpitch, dyaw are exactly 0 by default (`rot_noise` 0): the
// kinematics ignore rotation, and noise there only taught a policy to
// predict noise in dimensions that do nothing.
// The noise is a pure function of (seed, env step), so a plan made on a
// copy of the environment sees the same noise as the real episode.
// Stateless apart from the seed; thread-compatible.
#pragma once

#include <vector>

#include "services/robot/ensembler.h"
#include "services/tabletop/env.h"

namespace lamem::tabletop {

struct ExpertOptions {
  float speed = 0.03f;      // metres per step per axis
  float noise = 0.002f;     // sigma of translation noise, metres
  float rot_noise = 0.f;    // sigma of rotation noise, radians (0: droll/dpitch/dyaw exactly 0)
  uint64_t seed = 0;
};

// Where the expert is heading now: the waypoint of Task::NextGoal (after
// the cone-approach rule) and the gripper command it will give.
struct Waypoint {
  float x = 0, y = 0, z = 0;
  bool open = true;
};

class Expert {
 public:
  explicit Expert(ExpertOptions options = {}) : o_(options) {}
  // The action for the environment's current state.
  robot::Action Act(const TabletopEnv& env) const;
  // The next `horizon` actions: acts on a copy of env and steps it, so
  // chunk[k] is what the expert would do k steps from now if every earlier
  // action ran. Steps past the end of the episode repeat a resting action.
  std::vector<robot::Action> Plan(const TabletopEnv& env, int horizon) const;
  // The waypoint Act moves towards (the fingertip itself while in the intro).
  static Waypoint Target(const TabletopEnv& env);

 private:
  ExpertOptions o_;
};

constexpr float kTravelZ = 0.13f;

}  // namespace lamem::tabletop

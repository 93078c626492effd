// Environment: what RunEpisode drives. A world the robot observes through one
// rendered RGB camera image and its proprioceptive state, and changes with
// 7-DoF end-effector deltas
//   a = [dx, dy, dz, droll, dpitch, dyaw, gripper]   (metres, radians, >0.5 = open)
// with a task: an instruction and a success test. A policy whose checkpoint
// writes absolute targets [x, y, z, roll, pitch, yaw, gripper] is still
// executed through Apply: RunEpisode converts each executed action to a
// delta against State() first, delta[0:3] = a[0:3] - State()[0:3],
// delta[3:6] = 0 (the orientation target is fixed), gripper = a[6]
// (services/robot/action_space.h), and Apply clamps it as any delta.
// Implementations:
// SyntheticScene (services/robot/scene.h, a placeholder with no terminal
// state) and TabletopEnv (services/tabletop/, the benchmark tasks).
// Not thread-safe; one episode per instance.
#pragma once

#include <string>
#include <vector>

#include <opencv2/core.hpp>

#include "common/status.h"

namespace lamem::robot {

class Environment {
 public:
  virtual ~Environment() = default;
  virtual std::string Task() const = 0;         // task name, e.g. "restore"
  virtual std::string Instruction() const = 0;  // the language instruction of this episode
  // The current camera image, RGB8, size x size; a pure function of the state.
  virtual cv::Mat Render(int size) const = 0;
  // The proprioceptive vector as a real arm reports it, sent with every
  // Observation (Observation.state): [fingertip x, y, z, gripper_width] in
  // metres (base frame; gripper_width = finger spacing), in that order, so
  // absolute actions convert against its first three values.
  virtual std::vector<float> State() const = 0;
  // One action. Non-finite values are rejected (state unchanged); out-of-range
  // values are clamped (documented per implementation).
  virtual Status Apply(const float action[7]) = 0;
  virtual bool Success() const = 0;
  // Terminal: success, failure or the step budget spent. RunEpisode stops
  // executing actions once this is true.
  virtual bool Done() const = 0;
};

}  // namespace lamem::robot

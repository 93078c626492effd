// SyntheticScene: a small tabletop the robot client drives when no real robot
// is attached. Seeded layout (blocks of distinct colours on a table, a
// parallel gripper above it), rendered with OpenCV from a fixed oblique
// camera, with 7-DoF end-effector delta actions:
//   a = [dx, dy, dz, droll, dpitch, dyaw, gripper]   (metres, radians, 1 = open)
// Kinematics (explicit and deliberately simple): translation is applied and
// clamped to the workspace; rotation is accepted but ignored; closing the
// gripper within kGraspRadius of a block's top grasps it, the grasped block
// follows the gripper, opening releases it onto the table below.
// Non-finite actions are rejected; out-of-range deltas are clamped.
// Success: the first block rests on the second (the instruction); no terminal
// state. State(): [gripper x, y, z, finger spacing] in metres, the spacing
// by the tabletop's rule (services/tabletop/world.h FingerSpacing): open
// 2 * 0.028, closed 2 * 0.012, closed on a block 2 * (half its edge + 0.004).
// The benchmark tasks live in services/tabletop/.
// Value type; not thread-safe.
#pragma once

#include <array>
#include <cstdint>
#include <string>
#include <vector>

#include <opencv2/core.hpp>

#include "common/status.h"
#include "services/robot/environment.h"

namespace lamem::robot {

struct Block {
  std::array<float, 3> pos;  // centre, metres; z = height of the bottom face
  cv::Scalar colour;         // BGR
  std::string name;
};

class SyntheticScene : public Environment {
 public:
  static constexpr float kGraspRadius = 0.04f;
  static constexpr float kMaxDelta = 0.05f;  // metres per action, per axis
  static constexpr float kBlockSize = 0.04f;

  explicit SyntheticScene(uint64_t seed, int num_blocks = 3);

  // Renders the current state as RGB8, size x size (deterministic per state).
  cv::Mat Render(int size) const override;
  // Applies one 7-DoF action; rejects non-finite values.
  Status Apply(const float action[7]) override;
  std::vector<float> State() const override;

  const std::vector<Block>& blocks() const { return blocks_; }
  const std::array<float, 3>& gripper() const { return gripper_; }
  bool gripper_open() const { return open_; }
  int held() const { return held_; }
  std::string Instruction() const override;  // e.g. "put the red block on the blue block"
  std::string Task() const override { return "synthetic"; }
  bool Success() const override;
  bool Done() const override { return false; }

 private:
  std::vector<Block> blocks_;
  std::array<float, 3> gripper_{0.f, 0.f, 0.2f};
  bool open_ = true;
  int held_ = -1;
};

}  // namespace lamem::robot

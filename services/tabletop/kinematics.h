// Kinematics: how one 7-DoF action a = [dx, dy, dz, droll, dpitch, dyaw, g]
// changes the World. The rules are explicit and deliberately simple
// (docs/TABLETOP.md has the same list):
//  1. Validation: any non-finite entry rejects the whole action (kNonFinite),
//     the world is unchanged.
//  2. Translation: each of dx, dy, dz is clamped to +-kMaxDelta, then the
//     fingertip is clamped to the workspace (|x|, |y| <= kHalfWidth,
//     0 <= z <= kMaxZ); while holding, the held object may not go below the
//     table. Rotation (droll, dpitch, dyaw) is accepted and ignored: the
//     gripper stays vertical (the paper's action format, simplified motion).
//  3. Gripper: g > 0.5 commands open, otherwise closed.
//  4. Grasp: on an open -> closed transition with nothing held, the topmost
//     visible block, cup or ball whose centre is within kGraspXY of the
//     fingertip horizontally, with the fingertip between 25% and 100% of its
//     height, is grasped; it keeps its offset to the fingertip (carry).
//  5. Place: on a closed -> open transition the held object drops straight
//     down onto the highest support under its centre: a block's top, a
//     plate's top, a bowl's floor (centre inside the footprint), else the
//     table. Cups, balls and buttons are not supports.
//  6. Cover: a cup released with its centre within its radius of a visible
//     ball on the table covers the ball (the ball becomes invisible); a
//     covering cup lifted more than 1 cm uncovers it.
//  7. Press: an armed button is pressed when the fingertip is within its
//     radius horizontally and at most 5 mm above its top; it then disarms
//     until the fingertip rises 3 cm above its top or leaves its footprint.
//     A pressed button looks exactly like an unpressed one.
//  8. No collisions otherwise: the fingers pass through objects.
//  9. While World::arm_frozen (a task's intro) steps 2-7 are skipped.
// Stateless functions; thread-compatible.
#pragma once

#include <vector>

#include "common/status.h"
#include "services/tabletop/world.h"

namespace lamem::tabletop {

constexpr float kMaxDelta = 0.05f;   // metres per action, per axis
constexpr float kHalfWidth = 0.3f;   // workspace |x|, |y|
constexpr float kMaxZ = 0.35f;
constexpr float kGraspXY = 0.02f;
constexpr float kPressSlack = 0.005f;
constexpr float kRearm = 0.03f;

// What one step did (the tasks' success tests read these).
struct StepEvents {
  std::vector<int> pressed;  // buttons pressed this step
  int grasped = -1;
  int released = -1;
  int covered = -1;  // ball covered this step
};

// Checks an action: non-finite entries are an error naming the index.
Status ValidateAction(const float a[7]);
// Applies a validated action (rules 2-9).
StepEvents ApplyAction(const float a[7], World* w);
// Support height under (x, y) ignoring object `ignore` (rule 5).
float SupportHeight(const World& w, float x, float y, int ignore);
// The object whose support holds (x, y) at the given rest height, or -1.
int SupportUnder(const World& w, float x, float y, int ignore);

}  // namespace lamem::tabletop

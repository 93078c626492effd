// How one executed action becomes the end-effector delta Environment::Apply
// takes (docs/MODEL.md "Action space"). A chunk says what its rows are
// (ActionChunk.representation, from the checkpoint's action_space):
//   delta    a = [dx, dy, dz, droll, dpitch, dyaw, gripper]: applied as is
//   absolute a = [x, y, z, roll, pitch, yaw, gripper], targets in the robot's
//            base frame, converted with the state the environment reports
//            right now (Environment::State, fingertip x, y, z first):
//              delta[0:3] = a[0:3] - state[0:3]
//              delta[3:6] = 0   (the tabletop keeps the gripper vertical:
//                                its orientation target is fixed)
//              delta[6]   = a[6] (> 0.5 = open, as for deltas)
// The environment still clamps each axis (5 cm per action on the tabletop),
// so a far target is reached over several actions, each converted anew.
// Stateless functions; thread-safe.
#pragma once

#include <cstdint>
#include <vector>

#include "common/messages.h"
#include "common/status.h"
#include "services/robot/ensembler.h"

namespace lamem::robot {

// Unknown codes (anything but msg::ActionRepresentation) are
// INVALID_ARGUMENT naming `representation`.
Status CheckRepresentation(uint8_t representation);

// *delta = the delta to apply for action `a` of `representation` given the
// environment's current `state`. Absolute needs at least the 3 fingertip
// values in state (else INVALID_ARGUMENT naming the state's size).
Status ToDelta(uint8_t representation, const Action& a, const std::vector<float>& state, Action* delta);

}  // namespace lamem::robot

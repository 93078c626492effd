#include "services/robot/action_space.h"

#include <string>

namespace lamem::robot {

Status CheckRepresentation(uint8_t representation) {
  if (msg::IsKnownActionRepresentation(representation)) return Status::Ok();
  return {ErrorCode::kInvalidArgument, "representation: unknown code " + std::to_string(representation) +
                                           " (0 = delta, 1 = absolute)"};
}

Status ToDelta(uint8_t representation, const Action& a, const std::vector<float>& state, Action* delta) {
  LAMEM_RETURN_IF_ERROR(CheckRepresentation(representation));
  if (representation == static_cast<uint8_t>(msg::ActionRepresentation::kDelta)) {
    *delta = a;
    return Status::Ok();
  }
  if (state.size() < 3) {
    return {ErrorCode::kInvalidArgument, "absolute action needs the environment's state [x, y, z, ...], it reports " +
                                             std::to_string(state.size()) + " values"};
  }
  Action d{};
  for (int i = 0; i < 3; ++i) d[i] = a[i] - state[i];
  // d[3..5] stay 0: the orientation target is fixed (the gripper stays vertical).
  d[6] = a[6];
  *delta = d;
  return Status::Ok();
}

}  // namespace lamem::robot

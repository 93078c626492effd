#include "services/tabletop/expert.h"

#include <algorithm>
#include <cmath>

namespace lamem::tabletop {
namespace {

constexpr float kAlign = 0.006f;  // xy/z tolerance before the next phase
constexpr float kApproachRadius = 0.01f;  // inside it: straight down
constexpr float kApproachSlope = 0.6f;    // cone height per metre beyond it
constexpr float kMaxRelease = 0.015f;     // widest release gate (held object's centre to the goal)
constexpr float kReleaseHeight = 0.02f;   // highest the gripper may be above its resting height when it opens

struct Move {
  float x, y, z;
  bool open;
};

// Where to go next for a waypoint: along a cone around it. The waypoint's
// height grows with the horizontal distance still to go after this step's
// sideways move (kApproachSlope per metre beyond kApproachRadius, capped at
// kTravelZ), so the expert descends while it closes in. The slope keeps the
// cone's drop per step (at most 0.6 x 4.2 cm diagonally) within the 3 cm a
// step may descend, so the fingertip stays on it. Why a cone and not
// rise-travel-descend: that rule descends only once within 1 cm above the
// target, a gate a learned policy reading the scene on a 14-px patch grid
// (about 6 cm) rarely meets, so it hovers at travel height; on a cone the
// demonstrated action a few centimetres off is already "in and down".
Move Towards(const Gripper& g, float x, float y, float z, bool open, float speed) {
  const float nx = g.x + std::clamp(x - g.x, -speed, speed);
  const float ny = g.y + std::clamp(y - g.y, -speed, speed);
  const float d = std::hypot(nx - x, ny - y);
  const float cone = z + kApproachSlope * std::max(0.f, d - kApproachRadius);
  return {x, y, std::max(z, std::min(cone, kTravelZ)), open};
}

// Whether the fingers are close enough to an object to close on it: within
// half the grasp reach (kinematics' kGraspXY) horizontally, and within 8 mm
// (at most a fifth of its height) of its middle, inside the band in which
// rule 4 grasps. Why not kAlign: the same as ReleaseRadius's below. A 6 mm
// ball labelled "close" at one step; models that came within 5-7 mm of the
// block spent 50 of their 90 steps closing and re-opening beside it.
bool InGraspGate(const Gripper& g, const Object& o, float gz) {
  return std::hypot(g.x - o.x, g.y - o.y) <= 0.5f * kGraspXY &&
         std::fabs(g.z - gz) <= std::min(0.2f * o.height, 0.008f);
}

// How near the held object's centre must be to a place goal before the
// expert opens. Opening drops the object onto whatever support is under it
// (kinematics rule 5), so over a plate, bowl or block anywhere well inside
// the support is as good as its centre: the gate is half the support's
// radius, at most kMaxRelease (plate and bowl 1.5 cm, block 1 cm). Why not
// kAlign there too: a 6 mm ball is a state a learned policy reading a
// 14-px patch grid rarely reaches; on it the demonstrations label "open"
// at a single step, and models that carried the block to 1-1.3 cm of the
// centre hovered there until the episode ran out. On the bare table
// (restore) there is no support to
// be inside of, so the gate stays kAlign.
float ReleaseRadius(const World& w, const Goal& goal, int held) {
  const int s = SupportUnder(w, goal.x, goal.y, held);
  if (s < 0) return kAlign;
  return std::clamp(0.5f * w.objects[s].radius(), kAlign, kMaxRelease);
}

Move ForGoal(const World& w, const Goal& goal, float speed) {
  const Gripper& g = w.gripper;
  switch (goal.type) {
    case Goal::kWait:
      return {g.x, g.y, g.z, g.open};
    case Goal::kHome:
      return Towards(g, goal.x, goal.y, 0.2f, true, speed);
    case Goal::kPick:
    case Goal::kLift: {
      const Object& o = w.objects[goal.object];
      if (g.held == goal.object) return {g.x, g.y, 0.12f, false};  // lift
      if (g.held >= 0) return {g.x, g.y, g.z, true};                // drop what is wrong
      const float gz = o.z + 0.5f * o.height;
      if (InGraspGate(g, o, gz)) return {g.x, g.y, g.z, !g.open ? true : false};  // re-open, then close
      return Towards(g, o.x, o.y, gz, true, speed);
    }
    case Goal::kPlace: {
      const float rz = SupportHeight(w, goal.x, goal.y, g.held) - g.hold_dz + 0.004f;
      const float tx = goal.x - g.hold_dx, ty = goal.y - g.hold_dy;
      const bool over = std::hypot(g.x - tx, g.y - ty) <= ReleaseRadius(w, goal, g.held);
      if (over && g.z - rz <= kReleaseHeight) return {g.x, g.y, g.z, true};
      return Towards(g, tx, ty, rz, false, speed);
    }
    case Goal::kPress: {
      const Object& b = w.objects[goal.object];
      if (!b.armed) return {b.x, b.y, b.top() + 0.05f, true};
      return Towards(g, b.x, b.y, b.top() - 0.002f, true, speed);
    }
  }
  return {g.x, g.y, g.z, g.open};
}

// After a success (TabletopEnv::Settle) the goal is reached: the arm rises
// straight up to travel height with the gripper as it is, so a lifted object
// stays held and keeps rising, and a released one is left clear.
Move Next(const TabletopEnv& env, float speed) {
  const Gripper& g = env.world().gripper;
  if (env.Success()) return {g.x, g.y, kTravelZ, g.open};
  return ForGoal(env.world(), env.task().NextGoal(env.world()), speed);
}

}  // namespace

Waypoint Expert::Target(const TabletopEnv& env) {
  const Gripper& g = env.world().gripper;
  if (env.in_intro()) return {g.x, g.y, g.z, g.open};
  const Move m = Next(env, ExpertOptions{}.speed);
  return {m.x, m.y, m.z, m.open};
}

robot::Action Expert::Act(const TabletopEnv& env) const {
  robot::Action a{};
  const World& w = env.world();
  if (env.in_intro()) {
    a[6] = w.gripper.open ? 1.f : 0.f;
    return a;
  }
  const Move m = Next(env, o_.speed);
  Rng noise(o_.seed ^ 0x6e6f697365ull, static_cast<uint64_t>(env.steps()));
  const float target[3] = {m.x - w.gripper.x, m.y - w.gripper.y, m.z - w.gripper.z};
  for (int i = 0; i < 3; ++i) a[i] = std::clamp(target[i], -o_.speed, o_.speed) + o_.noise * noise.Normal();
  // 0 * Normal() could be -0.f; with no rotation noise the dims are a plain 0.
  if (o_.rot_noise != 0)
    for (int i = 3; i < 6; ++i) a[i] = o_.rot_noise * noise.Normal();
  a[6] = m.open ? 1.f : 0.f;
  return a;
}

std::vector<robot::Action> Expert::Plan(const TabletopEnv& env, int horizon) const {
  std::vector<robot::Action> out;
  TabletopEnv sim(env);
  for (int k = 0; k < horizon; ++k) {
    if (sim.Done()) {
      robot::Action rest{};
      rest[6] = sim.world().gripper.open ? 1.f : 0.f;
      out.push_back(rest);
      continue;
    }
    out.push_back(Act(sim));
    sim.Apply(out.back().data());
  }
  return out;
}

}  // namespace lamem::tabletop

#include "services/tabletop/kinematics.h"

#include <algorithm>
#include <cmath>
#include <string>

namespace lamem::tabletop {
namespace {

bool Contains(const Object& s, float x, float y) {
  if (s.kind == Kind::kBlock) return std::fabs(x - s.x) <= s.radius() && std::fabs(y - s.y) <= s.radius();
  return std::hypot(x - s.x, y - s.y) <= s.radius();
}

bool IsSupport(Kind k) { return k == Kind::kBlock || k == Kind::kPlate || k == Kind::kBowl; }
bool IsGraspable(Kind k) { return k == Kind::kBlock || k == Kind::kCup || k == Kind::kBall; }

}  // namespace

Status ValidateAction(const float a[7]) {
  for (int i = 0; i < 7; ++i) {
    if (!std::isfinite(a[i])) return {ErrorCode::kNonFinite, "action[" + std::to_string(i) + "] is not finite"};
  }
  return Status::Ok();
}

int SupportUnder(const World& w, float x, float y, int ignore) {
  int best = -1;
  float h = 0.f;
  for (size_t i = 0; i < w.objects.size(); ++i) {
    const Object& s = w.objects[i];
    if (static_cast<int>(i) == ignore || static_cast<int>(i) == w.gripper.held || !IsSupport(s.kind)) continue;
    if (Contains(s, x, y) && s.rest_height() > h) {
      h = s.rest_height();
      best = static_cast<int>(i);
    }
  }
  return best;
}

float SupportHeight(const World& w, float x, float y, int ignore) {
  int s = SupportUnder(w, x, y, ignore);
  return s < 0 ? 0.f : w.objects[s].rest_height();
}

StepEvents ApplyAction(const float a[7], World* w) {
  StepEvents ev;
  if (w->arm_frozen) return ev;
  Gripper& g = w->gripper;
  // Rule 2: clamped translation; rotation ignored.
  g.x = std::clamp(g.x + std::clamp(a[0], -kMaxDelta, kMaxDelta), -kHalfWidth, kHalfWidth);
  g.y = std::clamp(g.y + std::clamp(a[1], -kMaxDelta, kMaxDelta), -kHalfWidth, kHalfWidth);
  const float zmin = g.held >= 0 ? std::max(0.f, -g.hold_dz) : 0.f;
  g.z = std::clamp(g.z + std::clamp(a[2], -kMaxDelta, kMaxDelta), zmin, kMaxZ);
  const bool want_open = a[6] > 0.5f;
  // Rule 4: grasp on closing.
  if (g.open && !want_open && g.held < 0) {
    int pick = -1;
    for (size_t i = 0; i < w->objects.size(); ++i) {
      const Object& o = w->objects[i];
      if (!IsGraspable(o.kind) || !o.visible) continue;
      if (std::hypot(o.x - g.x, o.y - g.y) > kGraspXY) continue;
      if (g.z < o.z + 0.25f * o.height || g.z > o.top()) continue;
      if (pick < 0 || o.z > w->objects[pick].z) pick = static_cast<int>(i);
    }
    if (pick >= 0) {
      Object& o = w->objects[pick];
      g.held = pick;
      g.hold_dx = o.x - g.x;
      g.hold_dy = o.y - g.y;
      g.hold_dz = o.z - g.z;
      ev.grasped = pick;
    }
  }
  // Carry.
  if (g.held >= 0) {
    Object& o = w->objects[g.held];
    o.x = g.x + g.hold_dx;
    o.y = g.y + g.hold_dy;
    o.z = g.z + g.hold_dz;
  }
  // Rule 5: place on opening; rule 6: cover.
  if (!g.open && want_open && g.held >= 0) {
    const int i = g.held;
    g.held = -1;
    Object& o = w->objects[i];
    o.z = SupportHeight(*w, o.x, o.y, i);
    ev.released = i;
    if (o.kind == Kind::kCup && o.z == 0.f) {
      for (size_t b = 0; b < w->objects.size(); ++b) {
        Object& ball = w->objects[b];
        if (ball.kind == Kind::kBall && ball.visible && ball.z == 0.f &&
            std::hypot(ball.x - o.x, ball.y - o.y) < o.radius()) {
          ball.visible = false;
          ball.covered_by = i;
          ev.covered = static_cast<int>(b);
        }
      }
    }
  }
  g.open = want_open;
  for (auto& ball : w->objects) {
    if (ball.kind == Kind::kBall && ball.covered_by >= 0 && w->objects[ball.covered_by].z > 0.01f) {
      ball.visible = true;
      ball.covered_by = -1;
    }
  }
  // Rule 7: press.
  for (size_t i = 0; i < w->objects.size(); ++i) {
    Object& b = w->objects[i];
    if (b.kind != Kind::kButton) continue;
    const bool over = std::hypot(b.x - g.x, b.y - g.y) <= b.radius();
    if (b.armed && over && g.z <= b.top() + kPressSlack) {
      b.armed = false;
      ++b.presses;
      ev.pressed.push_back(static_cast<int>(i));
    } else if (!b.armed && (!over || g.z > b.top() + kRearm)) {
      b.armed = true;
    }
  }
  return ev;
}

}  // namespace lamem::tabletop

#include "services/tabletop/progress.h"

#include <algorithm>
#include <cmath>

namespace lamem::tabletop {

void EpisodeProgress::Observe(const TabletopEnv& env) {
  const World& w = env.world();
  if (goal_ < 0 && !env.in_intro()) {
    const Goal g = env.task().NextGoal(w);
    if ((g.type == Goal::kPick || g.type == Goal::kLift || g.type == Goal::kPress) && g.object >= 0 &&
        g.object < static_cast<int>(w.objects.size())) {
      goal_ = g.object;
      graspable_ = g.type != Goal::kPress;
    }
  }
  answer_ = env.task().answer();
  if (answer_ >= 0 && chosen_ < 0 && !env.in_intro()) {
    // Empty-handed, choosing is reaching into the look-alike's height (a
    // grasp); holding something, bringing it to just above it (a placement).
    const float reach = w.gripper.held >= 0 ? kChooseHeight : 0.f;
    if (env.task().DecisionAhead(w)) {
      for (int i : env.task().look_alikes()) {
        const Object& c = w.objects[i];
        if (std::hypot(w.gripper.x - c.x, w.gripper.y - c.y) <= c.radius() && w.gripper.z <= c.top() + reach) {
          chosen_ = i;
          break;
        }
      }
    }
    // A choice committed from higher up (the block dropped into a bowl, a
    // cup lifted at once): the look-alike nearest the fingertip then.
    if (chosen_ < 0 && env.outcome() != Outcome::kRunning) {
      double best = 1e9;
      for (int i : env.task().look_alikes()) {
        const double d = std::hypot(w.gripper.x - w.objects[i].x, w.gripper.y - w.objects[i].y);
        if (d < best) best = d, chosen_ = i;
      }
    }
  }
  if (goal_ < 0) return;
  const Object& o = w.objects[goal_];
  const double d = std::hypot(w.gripper.x - o.x, w.gripper.y - o.y);
  if (start_m_ < 0) start_m_ = d;
  reach_m_ = std::min(reach_m_, d);
  grasped_ = grasped_ || w.gripper.held == goal_;
}

}  // namespace lamem::tabletop

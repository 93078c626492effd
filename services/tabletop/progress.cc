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
  if (goal_ < 0) return;
  const Object& o = w.objects[goal_];
  const double d = std::hypot(w.gripper.x - o.x, w.gripper.y - o.y);
  if (start_m_ < 0) start_m_ = d;
  reach_m_ = std::min(reach_m_, d);
  grasped_ = grasped_ || w.gripper.held == goal_;
}

}  // namespace lamem::tabletop

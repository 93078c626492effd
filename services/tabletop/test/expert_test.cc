// Every scripted expert solves its task on >= 98% of 200 seeds (kinematics
// and task logic only, no rendering: this is the fast test), and it
// approaches its first object along a cone (expert.cc, Towards), it closes
// once within half the grasp reach (InGraspGate), and it opens over a
// support as soon as the held object is inside its release gate
// (ReleaseRadius).
#include <gtest/gtest.h>

#include <cmath>

#include "services/tabletop/env.h"
#include "services/tabletop/expert.h"
#include "services/tabletop/kinematics.h"
#include "services/tabletop/progress.h"

namespace lamem::tabletop {
namespace {

class ExpertSolves : public ::testing::TestWithParam<std::string> {};

TEST_P(ExpertSolves, AtLeast98PercentOf200Seeds) {
  int ok = 0, created = 0;
  std::string failures;
  for (uint64_t seed = 0; seed < 200; ++seed) {
    std::unique_ptr<TabletopEnv> env;
    Status s = TabletopEnv::Create(GetParam(), seed, {}, &env);
    ASSERT_TRUE(s.ok()) << s.ToString();
    ++created;
    Expert expert({.seed = seed});
    while (!env->Done()) ASSERT_TRUE(env->Apply(expert.Act(*env).data()).ok());
    if (env->Success()) {
      ++ok;
    } else if (failures.size() < 200) {
      failures += " " + std::to_string(seed) + (env->outcome() == Outcome::kFailure ? "F" : "T");
    }
  }
  RecordProperty("successes", ok);
  std::printf("%s: expert solves %d/%d\n", GetParam().c_str(), ok, created);
  EXPECT_GE(ok, 196) << "failed seeds (F failure, T out of steps):" << failures;
}

// The approach is "in and down": once the fingertip has caught up with the
// approach cone (episodes start 18-22 cm high, above it), whenever it is
// 2-8 cm (horizontally) from the object it is about to pick, lift or press
// it is below the travel height and within 1 cm (noise, one step's lag) of
// the cone: 0.6 m per m beyond 1 cm above the object's top, at most. A
// rise-travel-descend expert fails both checks.
TEST_P(ExpertSolves, ApproachesItsFirstObjectAlongACone) {
  int near_steps = 0;
  for (uint64_t seed = 0; seed < 50; ++seed) {
    std::unique_ptr<TabletopEnv> env;
    ASSERT_TRUE(TabletopEnv::Create(GetParam(), seed, {}, &env).ok());
    Expert expert({.seed = seed});
    EpisodeProgress p;
    p.Observe(*env);
    bool on_cone = false;
    while (!env->Done()) {
      ASSERT_TRUE(env->Apply(expert.Act(*env).data()).ok());
      p.Observe(*env);
      const World& w = env->world();
      if (p.goal_object() < 0 || w.gripper.held >= 0 || p.reach_cm() < 2.0) continue;
      const Object& o = w.objects[p.goal_object()];
      const float d = std::hypot(w.gripper.x - o.x, w.gripper.y - o.y);
      const float cone = std::min(o.top() + 0.6f * (d - 0.01f), kTravelZ);
      on_cone = on_cone || w.gripper.z <= cone + 0.005f;
      if (!on_cone || d < 0.02f || d > 0.08f) continue;
      ++near_steps;
      EXPECT_LT(w.gripper.z, kTravelZ - 0.01f) << "seed " << seed << " step " << env->steps();
      EXPECT_LT(w.gripper.z, cone + 0.01f) << "seed " << seed << " step " << env->steps() << " d " << d;
    }
  }
  EXPECT_GE(near_steps, 25);  // the check saw the approach (1-2 steps per seed)
}

// pick_place and stack: the expert releases the block once its centre is
// within half the support's radius of the centre (at most 1.5 cm), not only
// in the 6 mm ball every other subgoal uses. Every release lands inside that
// gate plus one step of noise and motion lag, and many land outside 6 mm: a
// 6 mm gate fails the second check, a gate wider than half the support the
// first.
TEST(ExpertReleases, InsideHalfTheSupportNotOnlyAtItsCentre) {
  for (const std::string task : {"pick_place", "stack"}) {
    int releases = 0, wide = 0;
    for (uint64_t seed = 0; seed < 60; ++seed) {
      std::unique_ptr<TabletopEnv> env;
      ASSERT_TRUE(TabletopEnv::Create(task, seed, {}, &env).ok());
      Expert expert({.seed = seed});
      while (!env->Done()) {
        const int held = env->world().gripper.held;
        ASSERT_TRUE(env->Apply(expert.Act(*env).data()).ok());
        const World& w = env->world();
        if (held < 0 || w.gripper.held >= 0) continue;
        const Object& b = w.objects[held];
        const int s = SupportUnder(w, b.x, b.y, held);
        ASSERT_GE(s, 0) << task << " seed " << seed << ": released over the table";
        const Object& sup = w.objects[s];
        const float d = std::hypot(b.x - sup.x, b.y - sup.y);
        const float gate = std::min(0.5f * sup.radius(), 0.015f);
        EXPECT_LE(d, gate + 0.006f) << task << " seed " << seed;
        ++releases;
        wide += d > 0.006f;
      }
    }
    std::printf("%s: %d releases, %d of them more than 6 mm off the centre\n", task.c_str(), releases, wide);
    EXPECT_GE(releases, 58) << task;
    EXPECT_GE(wide, releases / 4) << task;  // a 6 mm gate: 6 and 5 of 60; this one: 19 and 17
  }
}

// Every task: the expert closes on an object once the fingers are within
// half the grasp reach (1 cm) of it, not only in the 6 mm ball. Every grasp
// is inside that gate plus one step of noise, and many are beyond 6 mm.
TEST(ExpertGrasps, WithinHalfTheGraspReachNotOnlyAtTheCentre) {
  int grasps = 0, wide = 0;
  for (const std::string& task : TaskNames()) {
    for (uint64_t seed = 0; seed < 30; ++seed) {
      std::unique_ptr<TabletopEnv> env;
      ASSERT_TRUE(TabletopEnv::Create(task, seed, {}, &env).ok());
      Expert expert({.seed = seed});
      while (!env->Done()) {
        const bool held = env->world().gripper.held >= 0;
        ASSERT_TRUE(env->Apply(expert.Act(*env).data()).ok());
        const World& w = env->world();
        if (held || w.gripper.held < 0) continue;
        const float d = std::hypot(w.gripper.hold_dx, w.gripper.hold_dy);
        EXPECT_LE(d, 0.5f * kGraspXY + 0.006f) << task << " seed " << seed;
        ++grasps;
        wide += d > 0.006f;
      }
    }
  }
  std::printf("%d grasps, %d of them more than 6 mm off the object's centre\n", grasps, wide);
  EXPECT_GE(grasps, 150);
  EXPECT_GE(wide, grasps / 6);  // a 6 mm gate: 24 of 180; this one: 42
}

INSTANTIATE_TEST_SUITE_P(AllTasks, ExpertSolves, ::testing::ValuesIn(TaskNames()));

}  // namespace
}  // namespace lamem::tabletop

// EpisodeProgress (progress.h): the scripted expert reaches and grasps its
// first subgoal's object; an arm that never moves gets exactly its starting
// distance and no grasp.
#include <gtest/gtest.h>

#include <cmath>

#include "services/tabletop/env.h"
#include "services/tabletop/expert.h"
#include "services/tabletop/progress.h"

namespace lamem::tabletop {
namespace {

class ProgressOf : public ::testing::TestWithParam<std::string> {};

TEST_P(ProgressOf, ExpertReachesAndGraspsItsFirstSubgoal) {
  for (uint64_t seed = 0; seed < 20; ++seed) {
    std::unique_ptr<TabletopEnv> env;
    ASSERT_TRUE(TabletopEnv::Create(GetParam(), seed, {}, &env).ok());
    Expert expert({.seed = seed});
    EpisodeProgress p;
    p.Observe(*env);
    while (!env->Done()) {
      ASSERT_TRUE(env->Apply(expert.Act(*env).data()).ok());
      p.Observe(*env);
    }
    ASSERT_TRUE(env->Success()) << seed;
    ASSERT_GE(p.goal_object(), 0) << seed;
    EXPECT_LT(p.reach_cm(), 2.0) << seed;
    EXPECT_EQ(p.grasped_goal(), p.graspable_goal()) << seed;
    // Buttons are pressed, everything else picked or lifted.
    EXPECT_EQ(p.graspable_goal(), env->world().objects[p.goal_object()].kind != Kind::kButton) << seed;
  }
}

TEST_P(ProgressOf, StillArmGetsItsStartingDistance) {
  std::unique_ptr<TabletopEnv> env;
  ASSERT_TRUE(TabletopEnv::Create(GetParam(), 7, {}, &env).ok());
  EpisodeProgress p;
  p.Observe(*env);
  const float still[7] = {0, 0, 0, 0, 0, 0, 1};  // no motion, gripper open
  while (!env->Done()) {
    ASSERT_TRUE(env->Apply(still).ok());
    p.Observe(*env);
  }
  ASSERT_GE(p.goal_object(), 0);
  const World& w = env->world();
  const Object& o = w.objects[p.goal_object()];
  EXPECT_NEAR(p.reach_cm(), 100.0 * std::hypot(w.gripper.x - o.x, w.gripper.y - o.y), 1e-3);
  EXPECT_DOUBLE_EQ(p.reach_cm(), p.start_cm());
  EXPECT_GT(p.reach_cm(), 2.0);
  EXPECT_FALSE(p.grasped_goal());
}

INSTANTIATE_TEST_SUITE_P(AllTasks, ProgressOf, ::testing::ValuesIn(TaskNames()));

}  // namespace
}  // namespace lamem::tabletop

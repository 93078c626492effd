// EpisodeProgress (progress.h): the scripted expert reaches and grasps its
// first subgoal's object; an arm that never moves gets exactly its starting
// distance and no grasp. The decision readout: the expert chooses the
// task's answer, the expert of the same layout with another answer chooses
// that one (wrong here), a still arm chooses nothing.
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

// Drives `env` with the expert of `planned` (the same layout, maybe another
// answer), the two stepped in lockstep; returns the progress on `env`.
EpisodeProgress DriveWithExpertOf(TabletopEnv* env, TabletopEnv* planned, uint64_t seed) {
  Expert expert({.seed = seed});
  EpisodeProgress p;
  p.Observe(*env);
  while (!env->Done() && !planned->Done()) {
    const auto a = expert.Act(*planned);
    EXPECT_TRUE(planned->Apply(a.data()).ok());
    EXPECT_TRUE(env->Apply(a.data()).ok());
    p.Observe(*env);
  }
  return p;
}

TEST(DecisionReadout, TheExpertChoosesTheAnswerAndAnotherAnswersExpertChoosesWrong) {
  for (const std::string task : {"cue", "hidden"}) {
    int wrong_runs = 0;
    // 300 seeds: an earlier rule (3 cm of slack empty-handed too) scored the
    // expert's path low over another cup as a choice in 7 of 1000 hidden seeds.
    for (uint64_t seed = 0; seed < 300; ++seed) {
      std::unique_ptr<TabletopEnv> env, same;
      ASSERT_TRUE(TabletopEnv::Create(task, seed, {}, &env).ok());
      ASSERT_TRUE(TabletopEnv::Create(task, seed, {}, &same).ok());
      EpisodeProgress right = DriveWithExpertOf(env.get(), same.get(), seed);
      ASSERT_TRUE(right.has_decision()) << task;
      EXPECT_EQ(right.chosen(), env->task().answer()) << task << " " << seed;
      EXPECT_TRUE(right.chose_right()) << task << " " << seed;

      // The same layout, another answer: find an answer seed whose answer differs.
      for (int64_t a = 1; a < 50; ++a) {
        std::unique_ptr<TabletopEnv> truth, other;
        ASSERT_TRUE(TabletopEnv::Create(task, seed, {}, &truth).ok());
        ASSERT_TRUE(TabletopEnv::Create(task, seed, {.answer_seed = static_cast<int64_t>(seed) + 1000 * a}, &other).ok());
        if (other->task().answer() == truth->task().answer()) continue;
        EpisodeProgress p = DriveWithExpertOf(truth.get(), other.get(), seed);
        EXPECT_EQ(p.chosen(), other->task().answer()) << task << " " << seed;
        EXPECT_FALSE(p.chose_right()) << task << " " << seed;
        EXPECT_FALSE(truth->Success()) << task << " " << seed;
        ++wrong_runs;
        break;
      }
    }
    EXPECT_EQ(wrong_runs, 300) << task;
  }
}

TEST(DecisionReadout, StillArmChoosesNothingAndControlTasksHaveNoDecision) {
  const float still[7] = {0, 0, 0, 0, 0, 0, 1};
  for (const auto& task : TaskNames()) {
    std::unique_ptr<TabletopEnv> env;
    ASSERT_TRUE(TabletopEnv::Create(task, 4, {}, &env).ok());
    EpisodeProgress p;
    p.Observe(*env);
    while (!env->Done()) {
      ASSERT_TRUE(env->Apply(still).ok());
      p.Observe(*env);
    }
    EXPECT_EQ(p.has_decision(), task == "cue" || task == "hidden") << task;
    EXPECT_EQ(p.chosen(), -1) << task;
    EXPECT_FALSE(p.chose_right()) << task;
  }
}

}  // namespace
}  // namespace lamem::tabletop

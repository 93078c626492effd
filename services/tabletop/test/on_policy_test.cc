// RecordOnPolicy (on_policy.h): the model's actions are executed, the
// expert's plan from each visited state is the label; an expert share of 1
// reproduces the expert's own demonstration exactly; a real checkpoint
// drives it in-process. ExpertPolicy's handoff (expert_policy.h) hands the
// episode over exactly where the task's decision is ahead.
#include <gtest/gtest.h>

#include <cmath>

#include "services/robot/inprocess_policy.h"
#include "services/tabletop/expert.h"
#include "services/tabletop/expert_policy.h"
#include "services/tabletop/on_policy.h"
#include "tests/support/pipeline_fixture.h"

namespace lamem::tabletop {
namespace {

// A model that never moves: every chunk is 16 rows of "stay, gripper open".
class StillPolicy : public robot::Policy {
 public:
  bool Query(const msg::Observation& obs, robot::StepRecord* out, std::vector<msg::ServiceError>*) override {
    std::vector<float> rows(16 * 7, 0.f);
    for (int k = 0; k < 16; ++k) rows[k * 7 + 6] = 1.f;
    out->step = obs.step;
    out->chunk.episode_id = obs.episode_id;
    out->chunk.step = obs.step;
    out->chunk.actions = Tensor::F32({16u, 7u}, rows.data());
    ++queries;
    return true;
  }
  void SendControl(int64_t, msg::EpisodeCommand, int64_t, const std::string&) override {}
  int queries = 0;
};

std::unique_ptr<TabletopEnv> Env(const std::string& task, uint64_t seed) {
  std::unique_ptr<TabletopEnv> env;
  EXPECT_TRUE(TabletopEnv::Create(task, seed, {}, &env).ok());
  return env;
}

// Replays the recorded executed actions on a fresh environment and checks
// that each step's label is the expert's plan from that state.
void ExpectLabelsArePlans(const DemoEpisode& e, const std::string& task, uint64_t seed) {
  auto env = Env(task, seed);
  const Expert expert({.seed = e.expert_seed});
  for (size_t t = 0; t < e.steps.size(); ++t) {
    const auto plan = expert.Plan(*env, 16);
    ASSERT_EQ(e.steps[t].chunk.size(), plan.size());
    for (size_t k = 0; k < plan.size(); ++k)
      for (int i = 0; i < 7; ++i) ASSERT_EQ(e.steps[t].chunk[k][i], plan[k][i]) << "t " << t << " k " << k;
    ASSERT_TRUE(env->Apply(e.steps[t].action.data()).ok());
  }
}

TEST(OnPolicy, StillModelIsExecutedAndTheExpertLabelsEveryState) {
  auto env = Env("pick_place", 3);
  StillPolicy still;
  OnPolicyResult r = RecordOnPolicy(*env, still, {.episode_id = 1, .expert_seed = 3});
  const DemoEpisode& e = r.episode;
  EXPECT_TRUE(r.errors.empty());
  EXPECT_FALSE(e.success);
  ASSERT_EQ(static_cast<int>(e.steps.size()), env->task().budget());  // never done early
  EXPECT_EQ(r.model_queries, static_cast<int>(e.steps.size()));
  EXPECT_EQ(still.queries, static_cast<int>(e.steps.size()));
  for (const auto& s : e.steps) {
    for (int i = 0; i < 6; ++i) ASSERT_EQ(s.action[i], 0.f);
    ASSERT_NEAR(s.action[6], 1.f, 1e-6);  // an ensemble of identical rows
    ASSERT_EQ(s.state.size(), 9u);
    ASSERT_FALSE(s.rgb.empty());
  }
  // The expert would have moved: its labels after the intro are not "stay".
  float moved = 0;
  for (const auto& s : e.steps)
    if (!s.in_intro) moved = std::max(moved, std::fabs(s.chunk[0][0]) + std::fabs(s.chunk[0][1]));
  EXPECT_GT(moved, 0.02f);
  ExpectLabelsArePlans(e, "pick_place", 3);
}

TEST(OnPolicy, ExpertShareOneReproducesTheExpertsDemonstration) {
  for (const std::string task : {"stack", "count"}) {
    auto env = Env(task, 11);
    StillPolicy still;
    OnPolicyResult r = RecordOnPolicy(*env, still, {.episode_id = 1, .expert_seed = 11, .expert_share = 1.0});
    auto env2 = Env(task, 11);
    const DemoEpisode ref = RecordExpert(*env2, 11, 112, 16);
    ASSERT_TRUE(ref.success) << task;
    EXPECT_TRUE(r.episode.success) << task;
    EXPECT_EQ(r.model_queries, 0) << task;
    EXPECT_EQ(still.queries, static_cast<int>(r.episode.steps.size())) << task;  // the model still saw every step
    ASSERT_EQ(r.episode.steps.size(), ref.steps.size()) << task;
    for (size_t t = 0; t < ref.steps.size(); ++t)
      for (int i = 0; i < 7; ++i) ASSERT_NEAR(r.episode.steps[t].action[i], ref.steps[t].action[i], 1e-6) << t;
    ExpectLabelsArePlans(r.episode, task, 11);
  }
}

TEST(OnPolicy, HalfShareMixesTheTwoReproducibly) {
  auto run = [] {
    auto env = Env("restore", 5);
    StillPolicy still;
    return RecordOnPolicy(*env, still, {.episode_id = 1, .expert_seed = 5, .expert_share = 0.5});
  };
  const OnPolicyResult a = run(), b = run();
  const int n = static_cast<int>(a.episode.steps.size());
  EXPECT_GT(a.model_queries, n / 4);
  EXPECT_LT(a.model_queries, 3 * n / 4);
  ASSERT_EQ(a.episode.steps.size(), b.episode.steps.size());
  EXPECT_EQ(a.model_queries, b.model_queries);
  for (int t = 0; t < n; ++t)
    for (int i = 0; i < 7; ++i) ASSERT_EQ(a.episode.steps[t].action[i], b.episode.steps[t].action[i]);
  ExpectLabelsArePlans(a.episode, "restore", 5);
}

// The first step at which the expert, driving alone as lamem-eval runs it,
// has the task's decision ahead.
int32_t ExpertsDecisionStep(const std::string& task, uint64_t seed) {
  auto env = Env(task, seed);
  ExpertPolicy expert;
  expert.Reset(env.get(), seed);
  int32_t first = -1;
  robot::EpisodeHooks hooks;
  hooks.before_step = [&](int32_t t) {
    if (first < 0 && !env->in_intro() && env->task().DecisionAhead(env->world())) first = t;
  };
  robot::RunEpisode(expert, robot::RobotClientConfig{}, 1, *env, 0, env->task().budget(), hooks);
  EXPECT_TRUE(env->Success()) << task;
  return first;
}

TEST(Handoff, TheExpertDrivesUntilTheDecisionIsAheadThenThePolicyToTheEnd) {
  for (const std::string task : {"cue", "hidden", "restore"}) {
    const uint64_t seed = 6;
    auto env = Env(task, seed);
    StillPolicy still;
    ExpertPolicy handoff(16, &still);
    handoff.SetHandoff(true);
    handoff.Reset(env.get(), seed);
    int32_t through_from = -1;
    bool through_after = true;
    robot::EpisodeHooks hooks;
    hooks.after_step = [&](int32_t t, const cv::Mat&, const std::vector<robot::Action>&) {
      if (handoff.last_was_through() && through_from < 0) through_from = t;
      if (through_from >= 0) through_after = through_after && handoff.last_was_through();
    };
    robot::EpisodeResult r = robot::RunEpisode(handoff, robot::RobotClientConfig{}, 1, *env, 0, env->task().budget(), hooks);
    const int32_t expected = ExpertsDecisionStep(task, seed);
    ASSERT_GE(expected, 0) << task;
    EXPECT_EQ(handoff.handoff_step(), expected) << task;
    EXPECT_EQ(through_from, expected) << task;
    EXPECT_TRUE(through_after) << task;  // once handed over, never back
    EXPECT_EQ(still.queries, r.env_steps) << task;  // the policy saw every step
    EXPECT_FALSE(env->Success()) << task;  // a still arm does not finish
    if (task == "hidden") {
      EXPECT_EQ(expected, env->task().intro_steps());  // its decision is the first step
    }
    if (task == "cue") {
      EXPECT_GT(expected, env->task().intro_steps());  // the expert grasped first
    }
  }
  // Reset clears the handoff for the next episode.
  auto env = Env("cue", 1);
  StillPolicy still;
  ExpertPolicy handoff(16, &still);
  handoff.SetHandoff(true);
  handoff.Reset(env.get(), 1);
  robot::RunEpisode(handoff, robot::RobotClientConfig{}, 1, *env, 0, env->task().budget(), {});
  ASSERT_GE(handoff.handoff_step(), 0);
  handoff.Reset(env.get(), 1);
  EXPECT_EQ(handoff.handoff_step(), -1);
}

TEST(OnPolicy, HandoffRecordsTheExpertUntilTheDecisionThenTheShare) {
  const uint64_t seed = 6;
  const int32_t decision = ExpertsDecisionStep("cue", seed);
  ASSERT_GT(decision, 0);
  auto record = [&](double share) {
    auto env = Env("cue", seed);
    StillPolicy still;
    OnPolicyResult r = RecordOnPolicy(
        *env, still, {.episode_id = 1, .expert_seed = seed, .expert_share = share, .handoff = true});
    EXPECT_EQ(still.queries, static_cast<int>(r.episode.steps.size()));  // the model saw every step
    return r;
  };
  auto demo_env = Env("cue", seed);
  StillPolicy unused;
  const DemoEpisode demo =
      RecordOnPolicy(*demo_env, unused, {.episode_id = 1, .expert_seed = seed, .expert_share = 1.0}).episode;
  for (double share : {0.0, 0.5}) {
    const OnPolicyResult r = record(share);
    const int n = static_cast<int>(r.episode.steps.size());
    ASSERT_GT(n, decision) << share;
    // Up to the decision the expert alone drove, whatever the share: the
    // executed actions are its demonstration's.
    for (int t = 0; t < decision; ++t)
      for (int i = 0; i < 7; ++i) ASSERT_EQ(r.episode.steps[t].action[i], demo.steps[t].action[i]) << t;
    if (share == 0.0) {
      EXPECT_EQ(r.model_queries, n - decision);  // the model alone from the decision on
      EXPECT_FALSE(r.episode.success);           // a still arm does not put the block in a bowl
    } else {
      EXPECT_GT(r.model_queries, (n - decision) / 4);  // the share still mixes the expert in after it
      EXPECT_LT(r.model_queries, 3 * (n - decision) / 4);
    }
    ExpectLabelsArePlans(r.episode, "cue", seed);
  }
}

TEST(OnPolicy, RealCheckpointDrivesInProcess) {
  std::unique_ptr<robot::InProcessPolicy> model;
  ASSERT_TRUE(robot::InProcessPolicy::Create(testing::TinyCheckpoint(), &model).ok());
  auto env = Env("hidden", 2);
  OnPolicyResult r = RecordOnPolicy(*env, *model, {.episode_id = 7, .expert_seed = 2, .policy_seed = 2});
  EXPECT_TRUE(r.errors.empty()) << r.errors.front().message;
  ASSERT_GT(r.episode.steps.size(), 10u);
  EXPECT_EQ(r.model_queries, static_cast<int>(r.episode.steps.size()));
  ExpectLabelsArePlans(r.episode, "hidden", 2);
}

}  // namespace
}  // namespace lamem::tabletop

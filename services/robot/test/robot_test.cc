#include <gtest/gtest.h>

#include <cmath>
#include <limits>

#include "services/robot/action_space.h"
#include "services/robot/ensembler.h"
#include "services/robot/robot_client.h"
#include "services/robot/scene.h"

namespace lamem::robot {
namespace {

bool SameImage(const cv::Mat& a, const cv::Mat& b) {
  return a.size() == b.size() && a.type() == b.type() && cv::norm(a, b, cv::NORM_INF) == 0;
}

TEST(SyntheticScene, RenderIsDeterministicPerSeed) {
  SyntheticScene a(7), b(7), c(8);
  cv::Mat ia = a.Render(112), ib = b.Render(112), ic = c.Render(112);
  EXPECT_EQ(ia.rows, 112);
  EXPECT_EQ(ia.channels(), 3);
  EXPECT_TRUE(SameImage(ia, ib));
  EXPECT_FALSE(SameImage(ia, ic));
}

TEST(SyntheticScene, RejectsNonFiniteAndClampsHugeActions) {
  SyntheticScene s(1);
  float nan_action[7] = {0, std::numeric_limits<float>::quiet_NaN(), 0, 0, 0, 0, 1};
  auto before = s.gripper();
  EXPECT_EQ(s.Apply(nan_action).code(), ErrorCode::kNonFinite);
  EXPECT_EQ(s.gripper(), before);
  float huge[7] = {1e9f, -1e9f, 1e9f, 0, 0, 0, 1};
  EXPECT_TRUE(s.Apply(huge).ok());
  EXPECT_NEAR(s.gripper()[0], before[0] + SyntheticScene::kMaxDelta, 1e-6);
  EXPECT_NEAR(s.gripper()[1], before[1] - SyntheticScene::kMaxDelta, 1e-6);
}

TEST(SyntheticScene, GraspCarryRelease) {
  SyntheticScene s(3);
  const auto target = s.blocks()[0].pos;
  // Move above the block, descend, close, lift, move, open.
  auto move_to = [&](float x, float y, float z, float grip) {
    for (int i = 0; i < 40; ++i) {
      float a[7] = {x - s.gripper()[0], y - s.gripper()[1], z - s.gripper()[2], 0, 0, 0, grip};
      ASSERT_TRUE(s.Apply(a).ok());
    }
  };
  move_to(target[0], target[1], SyntheticScene::kBlockSize, 1);
  move_to(target[0], target[1], SyntheticScene::kBlockSize, 0);
  EXPECT_EQ(s.held(), 0);
  move_to(0.25f, 0.25f, 0.2f, 0);
  EXPECT_NEAR(s.blocks()[0].pos[0], 0.25f, 1e-5);
  move_to(0.25f, 0.25f, 0.2f, 1);
  EXPECT_EQ(s.held(), -1);
  EXPECT_FLOAT_EQ(s.blocks()[0].pos[2], 0.f) << "released block rests on the table";
}

TEST(ActionEnsembler, SingleChunkReturnsFirstAction) {
  ActionEnsembler e(4, 0.1f);
  std::vector<Action> chunk(16, Action{});
  chunk[0] = {1, 2, 3, 0, 0, 0, 1};
  chunk[1] = {9, 9, 9, 0, 0, 0, 0};
  Action a = e.Step(chunk);
  for (int i = 0; i < 7; ++i) EXPECT_FLOAT_EQ(a[i], chunk[0][i]);
}

TEST(ActionEnsembler, AveragesOverlappingPredictionsWithCosineWeights) {
  ActionEnsembler e(4, 0.1f);
  std::vector<Action> c0(16, Action{1, 0, 0, 0, 0, 0, 0});
  std::vector<Action> c1(16, Action{0, 1, 0, 0, 0, 0, 0});
  e.Step(c0);
  Action a = e.Step(c1);
  // Weights: newest agrees with itself (cos 1), the older is orthogonal (cos 0).
  const double w_new = std::exp(0.1), w_old = 1.0;
  EXPECT_NEAR(a[0], w_old / (w_new + w_old), 1e-6);
  EXPECT_NEAR(a[1], w_new / (w_new + w_old), 1e-6);
}

TEST(ActionEnsembler, AveragesOnlyTheNewestKChunks) {
  // K = 2: after three chunks the first must no longer count, whatever it
  // predicted for now. Each chunk predicts one constant action.
  ActionEnsembler e(2, 0.f);  // alpha 0: a plain mean of the kept chunks
  e.Step(std::vector<Action>(16, Action{100, 0, 0, 0, 0, 0, 0}));
  e.Step(std::vector<Action>(16, Action{2, 0, 0, 0, 0, 0, 0}));
  const Action a = e.Step(std::vector<Action>(16, Action{4, 0, 0, 0, 0, 0, 0}));
  EXPECT_FLOAT_EQ(a[0], 3.f);
  EXPECT_EQ(RobotClientConfig{}.ensemble_chunks, 2) << "K = 2 is the measured default (robot_client.h)";
}

TEST(SyntheticScene, StateIsFingertipAndFingerSpacing) {
  SyntheticScene s(3);
  auto st = s.State();
  ASSERT_EQ(st.size(), 4u);
  EXPECT_EQ(st[0], s.gripper()[0]);
  EXPECT_EQ(st[1], s.gripper()[1]);
  EXPECT_EQ(st[2], s.gripper()[2]);
  EXPECT_FLOAT_EQ(st[3], 2 * 0.028f);  // open
  float close_high[7] = {0, 0, 0, 0, 0, 0, 0};  // closes far above every block: holds nothing
  ASSERT_TRUE(s.Apply(close_high).ok());
  ASSERT_EQ(s.held(), -1);
  EXPECT_FLOAT_EQ(s.State()[3], 2 * 0.012f);  // closed on nothing
  float open[7] = {0, 0, 0, 0, 0, 0, 1};
  ASSERT_TRUE(s.Apply(open).ok());
  const auto target = s.blocks()[0].pos;
  for (int i = 0; i < 40; ++i) {
    float a[7] = {target[0] - s.gripper()[0], target[1] - s.gripper()[1],
                  SyntheticScene::kBlockSize - s.gripper()[2], 0, 0, 0, 1};
    ASSERT_TRUE(s.Apply(a).ok());
  }
  float grasp[7] = {0, 0, 0, 0, 0, 0, 0};
  ASSERT_TRUE(s.Apply(grasp).ok());
  ASSERT_EQ(s.held(), 0);
  EXPECT_FLOAT_EQ(s.State()[3], 2 * (SyntheticScene::kBlockSize / 2 + 0.004f));  // stopped by the block
}

TEST(ActionSpace, DeltaPassesAndAbsoluteConvertsAgainstTheState) {
  const std::vector<float> state = {0.1f, -0.05f, 0.2f, 0.056f};
  const Action a = {0.13f, -0.1f, 0.05f, 0.3f, -0.2f, 0.1f, 0.f};
  Action d{};
  ASSERT_TRUE(ToDelta(static_cast<uint8_t>(msg::ActionRepresentation::kDelta), a, state, &d).ok());
  EXPECT_EQ(d, a);
  ASSERT_TRUE(ToDelta(static_cast<uint8_t>(msg::ActionRepresentation::kAbsolute), a, state, &d).ok());
  EXPECT_FLOAT_EQ(d[0], 0.13f - 0.1f);
  EXPECT_FLOAT_EQ(d[1], -0.1f + 0.05f);
  EXPECT_FLOAT_EQ(d[2], 0.05f - 0.2f);
  EXPECT_EQ(d[3], 0.f);  // the orientation target is fixed: no rotation
  EXPECT_EQ(d[4], 0.f);
  EXPECT_EQ(d[5], 0.f);
  EXPECT_EQ(d[6], 0.f);  // gripper as commanded
  Status s = ToDelta(static_cast<uint8_t>(msg::ActionRepresentation::kAbsolute), a, {0.1f, 0.2f}, &d);
  EXPECT_EQ(s.code(), ErrorCode::kInvalidArgument);
  EXPECT_NE(s.message().find("2 values"), std::string::npos) << s.message();
  s = ToDelta(7, a, state, &d);
  EXPECT_EQ(s.code(), ErrorCode::kInvalidArgument);
  EXPECT_NE(s.message().find("representation"), std::string::npos) << s.message();
}

// A policy answering every query with one fixed chunk, recording what it saw.
class FixedPolicy : public Policy {
 public:
  FixedPolicy(Tensor actions, uint8_t representation) : actions_(std::move(actions)), representation_(representation) {}
  bool Query(const msg::Observation& obs, StepRecord* out, std::vector<msg::ServiceError>*) override {
    seen.push_back(obs.state);
    out->step = obs.step;
    out->chunk.actions = actions_;
    out->chunk.representation = representation_;
    return true;
  }
  void SendControl(int64_t, msg::EpisodeCommand, int64_t, const std::string&) override {}
  std::vector<std::vector<float>> seen;
  Tensor actions_;
  uint8_t representation_;
};

TEST(RunEpisode, ObservationsCarryTheStateAndAbsoluteTargetsAreReached) {
  SyntheticScene scene(3);
  // Every row the same absolute target: 12 cm away in x, so the 5 cm clamp
  // takes three actions; rotation targets are ignored, the gripper closes.
  const std::array<float, 3> start = scene.gripper();
  const Action target = {start[0] + 0.12f, start[1] - 0.03f, start[2] - 0.02f, 0.5f, 0.5f, 0.5f, 1.f};
  std::vector<float> rows;
  for (int i = 0; i < 16; ++i) rows.insert(rows.end(), target.begin(), target.end());
  FixedPolicy p(Tensor::F32({16, 7}, rows.data()), static_cast<uint8_t>(msg::ActionRepresentation::kAbsolute));
  std::vector<std::array<float, 3>> before;
  std::vector<Action> applied;
  EpisodeHooks hooks;
  hooks.before_step = [&](int32_t) { before.push_back(scene.gripper()); };
  hooks.after_step = [&](int32_t, const cv::Mat&, const std::vector<Action>& executed) {
    applied.insert(applied.end(), executed.begin(), executed.end());
  };
  EpisodeResult r = RunEpisode(p, RobotClientConfig{}, 1, scene, 1, 4, hooks);
  ASSERT_TRUE(r.completed);
  EXPECT_TRUE(r.errors.empty());
  ASSERT_EQ(p.seen.size(), 4u);
  for (size_t t = 0; t < 4; ++t) {
    ASSERT_EQ(p.seen[t].size(), 4u) << t;  // env.State() before each query
    for (int i = 0; i < 3; ++i) EXPECT_EQ(p.seen[t][i], before[t][i]) << t;
  }
  EXPECT_FLOAT_EQ(p.seen[0][3], 2 * 0.028f);
  // The hooks see the deltas Apply took: clamped to the target's remainder.
  ASSERT_EQ(applied.size(), 4u);
  EXPECT_NEAR(applied[0][0], 0.12f, 1e-6);
  EXPECT_NEAR(applied[1][0], 0.12f - SyntheticScene::kMaxDelta, 1e-6);
  for (const Action& d : applied) EXPECT_EQ(d[3] + d[4] + d[5], 0.f);
  EXPECT_NEAR(scene.gripper()[0], target[0], 1e-5);
  EXPECT_NEAR(scene.gripper()[1], target[1], 1e-5);
  EXPECT_NEAR(scene.gripper()[2], target[2], 1e-5);
  EXPECT_NEAR(applied[3][0], 0.f, 1e-5);  // reached: nothing more to do
}

TEST(RunEpisode, UnknownRepresentationEndsTheEpisodeWithARobotError) {
  SyntheticScene scene(3);
  FixedPolicy p(Tensor::Zeros(DType::kF32, {16, 7}), 9);
  EpisodeResult r = RunEpisode(p, RobotClientConfig{}, 1, scene, 1, 4);
  EXPECT_FALSE(r.completed);
  ASSERT_EQ(r.errors.size(), 1u);
  EXPECT_EQ(r.errors[0].stage, "robot");
  EXPECT_EQ(r.errors[0].code, static_cast<int32_t>(ErrorCode::kInvalidArgument));
  EXPECT_NE(r.errors[0].message.find("representation"), std::string::npos) << r.errors[0].message;
  EXPECT_EQ(r.env_steps, 0);
}

// A policy alternating delta and absolute chunks: the ensemble restarts at
// each switch, so every executed action is the newest chunk's own.
TEST(RunEpisode, ARepresentationSwitchRestartsTheEnsemble) {
  SyntheticScene scene(3);
  const auto g = scene.gripper();
  class Switching : public Policy {
   public:
    bool Query(const msg::Observation& obs, StepRecord* out, std::vector<msg::ServiceError>*) override {
      const bool absolute = obs.step % 2 == 1;
      // Delta: 1 cm in +x. Absolute: the current fingertip (no motion).
      const Action a = absolute ? Action{obs.state[0], obs.state[1], obs.state[2], 0, 0, 0, 1}
                                : Action{0.01f, 0, 0, 0, 0, 0, 1};
      std::vector<float> rows;
      for (int i = 0; i < 16; ++i) rows.insert(rows.end(), a.begin(), a.end());
      out->step = obs.step;
      out->chunk.actions = Tensor::F32({16, 7}, rows.data());
      out->chunk.representation = static_cast<uint8_t>(absolute ? msg::ActionRepresentation::kAbsolute
                                                                : msg::ActionRepresentation::kDelta);
      return true;
    }
    void SendControl(int64_t, msg::EpisodeCommand, int64_t, const std::string&) override {}
  } p;
  std::vector<Action> applied;
  EpisodeHooks hooks;
  hooks.after_step = [&](int32_t, const cv::Mat&, const std::vector<Action>& executed) {
    applied.insert(applied.end(), executed.begin(), executed.end());
  };
  RunEpisode(p, RobotClientConfig{}, 1, scene, 1, 4, hooks);
  ASSERT_EQ(applied.size(), 4u);
  EXPECT_FLOAT_EQ(applied[0][0], 0.01f);
  EXPECT_NEAR(applied[1][0], 0.f, 1e-6);  // not averaged with the delta chunk
  EXPECT_FLOAT_EQ(applied[2][0], 0.01f);
  EXPECT_NEAR(scene.gripper()[0], g[0] + 0.02f, 1e-6);
}

TEST(RobotClient, StepSeedIsAPureFunction) {
  EXPECT_EQ(StepSeed(42, 3), StepSeed(42, 3));
  EXPECT_NE(StepSeed(42, 3), StepSeed(42, 4));
  EXPECT_NE(StepSeed(42, 3), StepSeed(43, 3));
  EXPECT_GE(StepSeed(-1, 0), 0);
}

}  // namespace
}  // namespace lamem::robot

#include <gtest/gtest.h>

#include <cmath>
#include <limits>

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
  EXPECT_EQ(RobotClientConfig{}.ensemble_chunks, 2) << "docs/RESULTS.md 'Sixth recipe' measured the default";
}

TEST(RobotClient, StepSeedIsAPureFunction) {
  EXPECT_EQ(StepSeed(42, 3), StepSeed(42, 3));
  EXPECT_NE(StepSeed(42, 3), StepSeed(42, 4));
  EXPECT_NE(StepSeed(42, 3), StepSeed(43, 3));
  EXPECT_GE(StepSeed(-1, 0), 0);
}

}  // namespace
}  // namespace lamem::robot

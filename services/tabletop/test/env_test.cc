// Rendering is deterministic per seed; bad input to the environment (NaN,
// huge actions, wrong chunk shapes, unknown tasks, acting after the end) is
// clamped or rejected with a clear error.
#include <gtest/gtest.h>

#include <limits>

#include "services/robot/robot_client.h"
#include "services/tabletop/env.h"
#include "services/tabletop/expert.h"
#include "services/tabletop/renderer.h"

namespace lamem::tabletop {
namespace {

std::unique_ptr<TabletopEnv> Make(const std::string& task, uint64_t seed, EnvOptions o = {}) {
  std::unique_ptr<TabletopEnv> env;
  Status s = TabletopEnv::Create(task, seed, o, &env);
  EXPECT_TRUE(s.ok()) << s.ToString();
  return env;
}

bool Same(const cv::Mat& a, const cv::Mat& b) {
  return a.size() == b.size() && a.type() == b.type() && cv::norm(a, b, cv::NORM_INF) == 0;
}

TEST(TabletopEnv, RenderingIsDeterministicPerSeed) {
  for (const auto& task : TaskNames()) {
    auto a = Make(task, 11), b = Make(task, 11), c = Make(task, 12);
    Expert ea({.seed = 5}), eb({.seed = 5});
    for (int t = 0; t < 25 && !a->Done(); ++t) {
      cv::Mat ia = a->Render(112), ib = b->Render(112);
      ASSERT_EQ(ia.rows, 112);
      ASSERT_EQ(ia.type(), CV_8UC3);
      ASSERT_TRUE(Same(ia, ib)) << task << " step " << t;
      ASSERT_TRUE(a->Apply(ea.Act(*a).data()).ok());
      ASSERT_TRUE(b->Apply(eb.Act(*b).data()).ok());
    }
    EXPECT_FALSE(Same(Make(task, 11)->Render(112), c->Render(112))) << task << ": seeds 11 and 12 look the same";
  }
}

TEST(TabletopEnv, ClosedFingersShowWhetherTheyHoldSomething) {
  // The gripper closed over the pick block, once holding it and once having
  // missed it (everything else equal): the two must look different, and the
  // fingers that hold it stand wider (closer to open) than the empty ones.
  auto env = Make("pick_place", 3);
  World held = env->world();
  int block = -1;
  for (size_t i = 0; i < held.objects.size(); ++i) {
    if (held.objects[i].kind == Kind::kBlock) block = static_cast<int>(i);
  }
  ASSERT_GE(block, 0);
  const Object& o = held.objects[static_cast<size_t>(block)];
  held.gripper.x = o.x;
  held.gripper.y = o.y;
  held.gripper.z = o.z + 0.5f * o.height;
  held.gripper.open = false;
  World missed = held, open = held;
  held.gripper.held = block;
  open.gripper.open = true;
  const cv::Mat h = Render(held, 112), m = Render(missed, 112), p = Render(open, 112);
  EXPECT_FALSE(Same(h, m)) << "holding and having missed look the same";
  EXPECT_LT(cv::norm(h, p, cv::NORM_L1), cv::norm(m, p, cv::NORM_L1)) << "held fingers should stand near open";
}

TEST(TabletopEnv, RejectsNonFiniteActionsAndLeavesTheWorldAlone) {
  auto env = Make("pick_place", 3);
  const cv::Mat before = env->Render(64);
  for (float bad : {std::numeric_limits<float>::quiet_NaN(), std::numeric_limits<float>::infinity()}) {
    for (int i = 0; i < 7; ++i) {
      float a[7] = {0.01f, 0, 0, 0, 0, 0, 1};
      a[i] = bad;
      Status s = env->Apply(a);
      EXPECT_EQ(s.code(), ErrorCode::kNonFinite);
      EXPECT_NE(s.message().find("action[" + std::to_string(i) + "]"), std::string::npos) << s.message();
    }
  }
  EXPECT_EQ(env->steps(), 0);
  EXPECT_TRUE(Same(before, env->Render(64)));
}

TEST(TabletopEnv, ClampsHugeActionsToTheStepLimitAndWorkspace) {
  auto env = Make("stack", 4);
  const Gripper g0 = env->world().gripper;
  float huge[7] = {1e30f, -1e30f, 1e9f, 1e9f, -1e9f, 1e9f, 1e9f};
  ASSERT_TRUE(env->Apply(huge).ok());
  EXPECT_FLOAT_EQ(env->world().gripper.x, g0.x + kMaxDelta);
  EXPECT_FLOAT_EQ(env->world().gripper.y, g0.y - kMaxDelta);
  EXPECT_LE(env->world().gripper.z, kMaxZ);
  for (int i = 0; i < 100; ++i) ASSERT_TRUE(env->Apply(huge).ok() || env->Done());
  EXPECT_LE(env->world().gripper.x, kHalfWidth);
  EXPECT_GE(env->world().gripper.y, -kHalfWidth);
}

TEST(TabletopEnv, ActingAfterTheEndIsAnError) {
  auto env = Make("hidden", 1);
  float zero[7] = {0, 0, 0, 0, 0, 0, 1};
  while (!env->Done()) ASSERT_TRUE(env->Apply(zero).ok());
  EXPECT_FALSE(env->Success());
  EXPECT_EQ(env->Apply(zero).code(), ErrorCode::kOutOfRange);
}

TEST(TabletopEnv, UnknownTaskIsAnErrorNamingTheTasks) {
  std::unique_ptr<TabletopEnv> env;
  Status s = TabletopEnv::Create("juggle", 1, {}, &env);
  EXPECT_EQ(s.code(), ErrorCode::kInvalidArgument);
  EXPECT_NE(s.message().find("restore"), std::string::npos) << s.message();
}

// A policy that answers with a fixed (bad) chunk.
class FixedPolicy : public robot::Policy {
 public:
  explicit FixedPolicy(Tensor t) : t_(std::move(t)) {}
  bool Query(const msg::Observation& obs, robot::StepRecord* out, std::vector<msg::ServiceError>*) override {
    out->step = obs.step;
    out->chunk.actions = t_;
    return true;
  }
  void SendControl(int64_t, msg::EpisodeCommand, int64_t, const std::string&) override {}

 private:
  Tensor t_;
};

TEST(TabletopEnv, WrongChunkShapeEndsTheEpisodeWithARobotError) {
  for (auto shape : std::vector<std::vector<uint32_t>>{{16, 6}, {0, 7}, {7}, {2, 16, 7}}) {
    auto env = Make("count", 2);
    FixedPolicy p(Tensor::Zeros(DType::kF32, shape));
    robot::EpisodeResult r = robot::RunEpisode(p, {}, 1, *env, 1, 10);
    EXPECT_FALSE(r.completed);
    ASSERT_EQ(r.errors.size(), 1u);
    EXPECT_EQ(r.errors[0].stage, "robot");
    EXPECT_NE(r.errors[0].message.find("[H x 7]"), std::string::npos) << r.errors[0].message;
    EXPECT_EQ(r.env_steps, 0);
  }
  // NaN inside a well-shaped chunk: each bad action is skipped and reported.
  auto env = Make("count", 2);
  Tensor t = Tensor::Zeros(DType::kF32, {16, 7});
  t.f32()[2] = std::numeric_limits<float>::quiet_NaN();
  FixedPolicy p(t);
  robot::RobotClientConfig cfg;
  cfg.ensemble = false;
  cfg.execute_steps = 1;
  robot::EpisodeResult r = robot::RunEpisode(p, cfg, 1, *env, 1, 3);
  EXPECT_TRUE(r.completed);
  ASSERT_EQ(r.errors.size(), 3u);
  EXPECT_EQ(r.errors[0].code, static_cast<int32_t>(ErrorCode::kNonFinite));
  EXPECT_EQ(env->steps(), 0);
}

}  // namespace
}  // namespace lamem::tabletop

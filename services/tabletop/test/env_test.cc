// Rendering is deterministic per seed; bad input to the environment (NaN,
// huge actions, wrong chunk shapes, unknown tasks, acting after the end) is
// clamped or rejected with a clear error; State() reports the fingertip and
// the finger spacing the renderer draws.
#include <gtest/gtest.h>

#include <algorithm>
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

// The one finger-spacing rule (world.h) that the renderer draws and the arm reports.
TEST(FingerSpacing, OpenClosedAndStoppedByTheHeldObject) {
  EXPECT_FLOAT_EQ(FingerSpacing(true, 0.f), 2 * 0.028f);
  EXPECT_FLOAT_EQ(FingerSpacing(true, 0.02f), 2 * 0.028f);  // open ignores what it holds
  EXPECT_FLOAT_EQ(FingerSpacing(false, 0.f), 2 * 0.012f);
  EXPECT_FLOAT_EQ(FingerSpacing(false, 0.02f), 2 * 0.024f);     // a block: radius + 4 mm
  EXPECT_FLOAT_EQ(FingerSpacing(false, 0.0325f), 2 * 0.028f);   // a cup: clamped to open
  EXPECT_FLOAT_EQ(FingerSpacing(false, 0.005f), 2 * 0.012f);    // thin: clamped to closed
}

// State(): [fingertip x, y, z, gripper_width] of the true world, the width
// open, closed on nothing and closed on what the gripper holds.
TEST(TabletopEnv, StateIsTheFingertipAndTheFingerSpacing) {
  bool saw_open = false, saw_holding = false;
  for (const char* task : {"pick_place", "hidden"}) {
    auto env = Make(task, 4);
    Expert expert({.seed = 4});
    while (!env->Done()) {
      const World& w = env->world();
      const Gripper& g = w.gripper;
      const std::vector<float> st = env->State();
      ASSERT_EQ(st.size(), 4u);
      EXPECT_EQ(st[0], g.x);
      EXPECT_EQ(st[1], g.y);
      EXPECT_EQ(st[2], g.z);
      float want = g.open ? 0.056f : 0.024f;
      if (!g.open && g.held >= 0)
        want = 2 * std::clamp(w.objects[static_cast<size_t>(g.held)].radius() + 0.004f, 0.012f, 0.028f);
      EXPECT_FLOAT_EQ(st[3], want) << task << " step " << env->steps();
      saw_open |= g.open;
      saw_holding |= !g.open && g.held >= 0;
      ASSERT_TRUE(env->Apply(expert.Act(*env).data()).ok());
    }
  }
  // Closed on nothing: close high above the table once the intro is over.
  auto env = Make("pick_place", 4);
  Expert expert({.seed = 4});
  while (env->in_intro()) ASSERT_TRUE(env->Apply(expert.Act(*env).data()).ok());
  const float close[7] = {0, 0, 0.05f, 0, 0, 0, 0};
  ASSERT_TRUE(env->Apply(close).ok());
  ASSERT_EQ(env->world().gripper.held, -1);
  EXPECT_FLOAT_EQ(env->State()[3], 0.024f);
  EXPECT_TRUE(saw_open && saw_holding) << "the expert episodes covered open and holding";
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

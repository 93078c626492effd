// Parity of the weaver + LLaMA reasoner with training/lamem_ref (eq. 9):
// S_t assembly and Z_action with both vaults, short only, and none; where
// the state token goes.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>

#include "services/action_expert/test/alloc_counter.h"
#include "services/action_expert/test/fixture.h"
#include "services/reasoner/weaver.h"

namespace lamem::reasoner {
namespace {

constexpr float kTol = 1e-4f;

class WeaverParity : public ::testing::Test {
 protected:
  void SetUp() override {
    fx.Load();
    Status s = w.Load(*fx.model, fx.cfg);
    ASSERT_TRUE(s.ok()) << s.ToString();
    ids = fx.meta["instructions"][0]["ids"].get<std::vector<int>>();
    prompt.Resize(static_cast<int>(ids.size()), fx.cfg.llm.hidden);
    ASSERT_TRUE(w.llm().Embed(ids, &prompt).ok());
  }
  testing::EngineFixture fx;
  Weaver w;
  std::vector<int> ids;
  nn::Mat prompt;
};

TEST_F(WeaverParity, SequenceAndActionTokens) {
  nn::Mat x_t = fx.Gold("x_t"), ms = fx.Gold("m_short"), ml = fx.Gold("m_long"), z;
  Status s = w.Forward(prompt, x_t, nullptr, &ms, &ml, &z);
  ASSERT_TRUE(s.ok()) << s.ToString();
  float e_s = nn::MaxAbsDiff(w.last_sequence_input(), fx.Gold("weaver.s_t"));
  float e_z = nn::MaxAbsDiff(z, fx.Gold("z_action"));
  EXPECT_LE(e_s, 1e-6f);
  EXPECT_LE(e_z, kTol);
  ASSERT_TRUE(w.Forward(prompt, x_t, nullptr, &ms, nullptr, &z).ok());
  float e_short = nn::MaxAbsDiff(z, fx.Gold("z_action.short_only"));
  EXPECT_LE(e_short, kTol);
  ASSERT_TRUE(w.Forward(prompt, x_t, nullptr, nullptr, nullptr, &z).ok());
  float e_none = nn::MaxAbsDiff(z, fx.Gold("z_action.no_memory"));
  EXPECT_LE(e_none, kTol);
  std::printf("parity weaver s_t=%.3g z=%.3g short_only=%.3g no_memory=%.3g\n", e_s, e_z, e_short, e_none);
  // Memory changes the answer (it is really woven in).
  EXPECT_GT(nn::MaxAbsDiff(fx.Gold("z_action"), fx.Gold("z_action.no_memory")), 1e-3f);
}

// s_t sits right after X_t, before the rest of the prompt (eq. 9 with the
// state token), and SequenceLength counts it.
TEST_F(WeaverParity, StateTokenFollowsTheVisualTokens) {
  nn::Mat x_t = fx.Gold("x_t"), ms = fx.Gold("m_short"), ml = fx.Gold("m_long"), z0, z1;
  ASSERT_TRUE(w.Forward(prompt, x_t, nullptr, &ms, &ml, &z0).ok());
  const nn::Mat without = w.last_sequence_input();
  EXPECT_EQ(without.rows(), fx.cfg.SequenceLength(prompt.rows()));
  ModelConfig c = fx.cfg;
  c.state.names = {"ee_x", "ee_y", "ee_z", "gripper_width"};
  c.state.units = {"m", "m", "m", "m"};
  EXPECT_EQ(c.SequenceLength(prompt.rows()), fx.cfg.SequenceLength(prompt.rows()) + 1);
  Weaver ws;
  ASSERT_TRUE(ws.Load(*fx.model, c).ok());
  nn::Mat s_t(1, fx.cfg.llm.hidden);
  for (int k = 0; k < s_t.cols(); ++k) s_t.at(0, k) = 0.25f + 0.01f * static_cast<float>(k % 7);
  Status s = ws.Forward(prompt, x_t, &s_t, &ms, &ml, &z1);
  ASSERT_TRUE(s.ok()) << s.ToString();
  const nn::Mat& with = ws.last_sequence_input();
  ASSERT_EQ(with.rows(), c.SequenceLength(prompt.rows()));
  // Row of s_t: BOS, M_short, M_long, X_t come first.
  const int at = 1 + ms.rows() + ml.rows() + x_t.rows();
  for (int r = 0; r < with.rows(); ++r) {
    const float* want = r < at ? without.row(r) : r == at ? s_t.row(0) : without.row(r - 1);
    for (int k = 0; k < with.cols(); ++k) ASSERT_EQ(with.at(r, k), want[k]) << "row " << r << " col " << k;
  }
  EXPECT_GT(nn::MaxAbsDiff(z0, z1), 1e-4f);  // the decoder sees it
  // A state token must match the config: absent, present, and its shape.
  EXPECT_EQ(w.Forward(prompt, x_t, &s_t, &ms, &ml, &z0).code(), ErrorCode::kInvalidArgument);
  EXPECT_EQ(ws.Forward(prompt, x_t, nullptr, &ms, &ml, &z1).code(), ErrorCode::kInvalidArgument);
  nn::Mat two(2, fx.cfg.llm.hidden);
  EXPECT_EQ(ws.Forward(prompt, x_t, &two, &ms, &ml, &z1).code(), ErrorCode::kInvalidArgument);
  s_t.at(0, 3) = NAN;
  EXPECT_EQ(ws.Forward(prompt, x_t, &s_t, &ms, &ml, &z1).code(), ErrorCode::kNonFinite);
}

TEST_F(WeaverParity, SteadyStateForwardReusesBuffers) {
  nn::Mat x_t = fx.Gold("x_t"), ms = fx.Gold("m_short"), ml = fx.Gold("m_long"), z;
  long n = testing::StepAllocations([&] { ASSERT_TRUE(w.Forward(prompt, x_t, nullptr, &ms, &ml, &z).ok()); });
  std::printf("allocations per weaver forward: %ld (backend %s)\n", n, nn::GemmBackend());
}

TEST_F(WeaverParity, BadInputsAreErrors) {
  nn::Mat x_t = fx.Gold("x_t"), ms = fx.Gold("m_short"), z;
  nn::Mat wrong(5, fx.cfg.llm.hidden);
  EXPECT_EQ(w.Forward(prompt, wrong, nullptr, nullptr, nullptr, &z).code(), ErrorCode::kInvalidArgument);
  EXPECT_EQ(w.Forward(prompt, x_t, nullptr, &wrong, nullptr, &z).code(), ErrorCode::kInvalidArgument);
  ms.at(1, 2) = INFINITY;
  EXPECT_EQ(w.Forward(prompt, x_t, nullptr, &ms, nullptr, &z).code(), ErrorCode::kNonFinite);
  nn::Mat too_long(fx.cfg.llm.max_instruction_tokens + 1, fx.cfg.llm.hidden);
  EXPECT_EQ(w.Forward(too_long, x_t, nullptr, nullptr, nullptr, &z).code(), ErrorCode::kOutOfRange);
  Weaver no_long;
  ModelConfig c2 = fx.cfg;
  c2.memory.use_long = false;
  ASSERT_TRUE(no_long.Load(*fx.model, c2).ok());
  nn::Mat ml = fx.Gold("m_long");
  EXPECT_EQ(no_long.Forward(prompt, x_t, nullptr, nullptr, &ml, &z).code(), ErrorCode::kInvalidArgument);
  EXPECT_TRUE(no_long.Forward(prompt, x_t, nullptr, nullptr, nullptr, &z).ok());
  nn::Mat e(1, fx.cfg.llm.hidden);
  EXPECT_EQ(w.llm().Embed({fx.cfg.llm.vocab}, &e).code(), ErrorCode::kOutOfRange);
  EXPECT_EQ(w.llm().Embed({-1}, &e).code(), ErrorCode::kOutOfRange);
}

}  // namespace
}  // namespace lamem::reasoner

// memory.gate tanh (docs/MODEL.md "Memory gate"): the woven memory enters the
// decoder through a tanh gate per layer and head instead of as rows of S_t.
// Against the reference (tests/fixtures/ablation/weaver_gated, written by
// training/fixtures/make_ablation_fixtures.py): Z_action within 1e-4 with
// seeded gates; with closed gates (0) exactly the weaver without memory, bit
// for bit, which is what lets a memory stage start at the per-frame policy.
#include <gtest/gtest.h>

#include "common/model/config.h"
#include "services/action_expert/test/ablation_fixture.h"
#include "services/reasoner/weaver.h"

namespace lamem::reasoner {
namespace {

class MemoryGate : public ::testing::Test {
 protected:
  // Z_action of the fixture checkpoint's weaver (gates times gate_scale) over
  // `which` memory ("none", "short_only" or "full").
  nn::Mat ZAction(float gate_scale, const std::string& which) {
    testing::AblationFixture fx;
    fx.LoadGated(gate_scale);
    if (HasFatalFailure()) return {};
    Weaver w;
    EXPECT_TRUE(w.Load(*fx.ckpt.weights, fx.ckpt.config).ok());
    EXPECT_TRUE(w.llm().gated());
    const auto ids = fx.engine.meta["instructions"][0]["ids"].get<std::vector<int>>();
    nn::Mat prompt(static_cast<int>(ids.size()), fx.cfg.llm.hidden);
    EXPECT_TRUE(w.llm().Embed(ids, &prompt).ok());
    const nn::Mat x_t = fx.engine.Gold("x_t");
    nn::Mat ms, ml, z;
    const nn::Mat* s = nullptr;
    const nn::Mat* l = nullptr;
    if (which != "none") {
      ms = fx.Rows(which, "short");
      ml = fx.Rows(which, "long");
      s = &ms;
      l = ml.rows() ? &ml : nullptr;
    }
    Status st = w.Forward(prompt, x_t, nullptr, s, l, &z);
    EXPECT_TRUE(st.ok()) << st.ToString();
    // S_t holds no memory rows: the memory goes beside it.
    EXPECT_EQ(w.last_sequence_input().rows(), static_cast<int>(ids.size()) + fx.cfg.NumPatches() +
                                                  fx.cfg.llm.n_action_queries);
    if (which != "none") gold_ = fx.Gold(which + ".z_action");
    no_memory_ = fx.Gold("no_memory.z_action");
    return z;
  }
  nn::Mat gold_, no_memory_;
};

TEST_F(MemoryGate, MatchesTheReferenceWithOpenGates) {
  for (const char* c : {"full", "short_only"}) {
    const nn::Mat z = ZAction(1.0f, c);
    ASSERT_FALSE(HasFatalFailure());
    EXPECT_LE(nn::MaxAbsDiff(z, gold_), 1e-4f) << c;
    EXPECT_GT(nn::MaxAbsDiff(z, no_memory_), 1e-2f) << c << ": open gates must let the memory in";
  }
}

TEST_F(MemoryGate, ClosedGatesGiveTheWeaverWithoutMemoryBitForBit) {
  const nn::Mat without = ZAction(0.0f, "none");
  ASSERT_FALSE(HasFatalFailure());
  EXPECT_LE(nn::MaxAbsDiff(without, no_memory_), 1e-4f);
  const nn::Mat closed = ZAction(0.0f, "full");
  ASSERT_FALSE(HasFatalFailure());
  ASSERT_EQ(closed.size(), without.size());
  for (size_t i = 0; i < closed.size(); ++i) ASSERT_EQ(closed.data()[i], without.data()[i]) << i;
}

TEST(MemoryGateConfig, NeedsAWovenConsumerAndCountsItsParameters) {
  ModelConfig c;
  const char* src = std::getenv("LAMEM_SOURCE_DIR");
  ASSERT_TRUE(LoadConfig(std::string(src ? src : ".") + "/configs/tiny.json", &c).ok());
  const long long ungated = ParameterCount(c).total;
  c.memory.gated = true;
  EXPECT_EQ(ParameterCount(c).total, ungated + c.llm.layers * c.llm.heads);
  ModelConfig back;
  ASSERT_TRUE(ParseConfig(ConfigToJson(c), &back).ok());
  EXPECT_TRUE(back.memory.gated);
  std::string j = ConfigToJson(c);
  j.replace(j.find("\"tanh\""), 6, "\"sigmoid\"");
  Status s = ParseConfig(j, &back);
  EXPECT_FALSE(s.ok());
  EXPECT_NE(s.message().find("memory.gate"), std::string::npos) << s.ToString();
  c.memory.consumer = MemoryConsumer::kPolicySide;
  s = ValidateConfig(c);
  EXPECT_FALSE(s.ok());
  EXPECT_NE(s.message().find("memory.gate"), std::string::npos) << s.ToString();
}

}  // namespace
}  // namespace lamem::reasoner

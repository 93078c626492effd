// ReasonerStage under the Table-4 ablations (memory.consumer policy_side /
// raw_retrieval): S_t is woven without memory tokens (Z_action equals the
// reference weaver without memory, eq. 9), the MemoryTokens' tensors travel
// on unchanged in ActionTokens.memory_short / memory_long, and their shapes
// are checked (common/memory_conditioning.h). Under the weaver the new
// fields are [0 x C].
#include <gtest/gtest.h>

#include <optional>
#include <vector>

#include "common/service/tensor_mat.h"
#include "services/action_expert/test/ablation_fixture.h"
#include "services/reasoner/reasoner_stage.h"
#include "services/reasoner/weaver.h"

namespace lamem::reasoner {
namespace {

struct Harness {
  std::unique_ptr<ReasonerStage> stage;
  std::vector<msg::ActionTokens> out;
  std::vector<Status> errors;
  msg::EncodedObservation encoded;

  void Create(const weights::Checkpoint& ckpt, const testing::EngineFixture& fx) {
    Status s = ReasonerStage::Create(
        ckpt, std::chrono::milliseconds(1000), [this](const msg::ActionTokens& a) { out.push_back(a); },
        [this](int64_t, int32_t, const Status& st) { errors.push_back(st); }, &stage);
    ASSERT_TRUE(s.ok()) << s.ToString();
    Weaver w;
    ASSERT_TRUE(w.Load(*fx.model, fx.cfg).ok());
    const auto ids = fx.meta["instructions"][0]["ids"].get<std::vector<int>>();
    nn::Mat prompt(static_cast<int>(ids.size()), fx.cfg.llm.hidden);
    ASSERT_TRUE(w.llm().Embed(ids, &prompt).ok());
    encoded.episode_id = 5;
    encoded.seed = 11;
    encoded.visual_tokens = service::MatToTensor(fx.Gold("x_t"));
    encoded.instruction_tokens = service::MatToTensor(prompt);
  }
  // Sends step t's halves; returns the emitted tokens, if any.
  std::optional<msg::ActionTokens> Step(int32_t t, const Tensor& ms, const Tensor& ml) {
    out.clear();
    errors.clear();
    msg::EncodedObservation e = encoded;
    e.step = t;
    msg::MemoryTokens m;
    m.episode_id = e.episode_id;
    m.step = t;
    m.memory_short = ms;
    m.memory_long = ml;
    stage->OnMemory(std::move(m));
    stage->OnEncoded(std::move(e));
    if (out.empty()) return std::nullopt;
    return out.back();
  }
};

class ReasonerAblation : public ::testing::TestWithParam<MemoryConsumer> {
 protected:
  void SetUp() override {
    fx.Load(GetParam());
    if (HasFatalFailure()) return;
    h.Create(fx.ckpt, fx.engine);
  }
  Tensor Rows(const std::string& c, const char* which) { return service::MatToTensor(fx.Rows(c, which)); }
  testing::AblationFixture fx;
  Harness h;
};

TEST_P(ReasonerAblation, WeavesWithoutMemoryAndForwardsTheRows) {
  const Tensor ms = Rows("full", "short"), ml = Rows("full", "long");
  auto a = h.Step(0, ms, ml);
  ASSERT_TRUE(a.has_value()) << (h.errors.empty() ? "" : h.errors[0].ToString());
  nn::Mat z;
  service::TensorToMat(a->action_tokens, &z);
  EXPECT_LE(nn::MaxAbsDiff(z, fx.engine.Gold("z_action.no_memory")), 1e-4f);
  EXPECT_TRUE(a->memory_short == ms);
  EXPECT_TRUE(a->memory_long == ml);
  EXPECT_EQ(a->seed, 11);
  // f16 rows (any float dtype the memory service might send) pass unchanged.
  const Tensor ms16 = ms.ToDType(DType::kF16);
  a = h.Step(1, ms16, ml);
  ASSERT_TRUE(a.has_value());
  EXPECT_TRUE(a->memory_short == ms16);
}

TEST_P(ReasonerAblation, BadMemoryShapesAreRefusedByName) {
  const uint32_t C = static_cast<uint32_t>(fx.cfg.llm.hidden);
  const Tensor ms = Rows("full", "short"), ml = Rows("full", "long");
  const uint32_t n_s = ms.shape[0];
  EXPECT_FALSE(h.Step(0, Tensor::Zeros(DType::kF32, {n_s + 1, C}), ml).has_value());
  ASSERT_FALSE(h.errors.empty());
  EXPECT_NE(h.errors[0].message().find("memory_short"), std::string::npos) << h.errors[0].message();
  EXPECT_FALSE(h.Step(1, ms, Tensor::Zeros(DType::kF32, {ml.shape[0], C + 1})).has_value());
  ASSERT_FALSE(h.errors.empty());
  EXPECT_NE(h.errors[0].message().find("memory_long"), std::string::npos) << h.errors[0].message();
  Tensor nan = ms;
  nan.f32()[5] = NAN;
  EXPECT_FALSE(h.Step(2, nan, ml).has_value());
  ASSERT_FALSE(h.errors.empty());
  EXPECT_EQ(h.errors[0].code(), ErrorCode::kNonFinite);
  if (GetParam() == MemoryConsumer::kRawRetrieval) {
    // Vaults filling up: 0 or k units pass, a partial unit does not.
    EXPECT_TRUE(h.Step(3, Rows("empty", "short"), Rows("empty", "long")).has_value());
    EXPECT_TRUE(h.Step(4, Rows("partial", "short"), Rows("partial", "long")).has_value());
    EXPECT_FALSE(h.Step(5, Tensor::Zeros(DType::kF32, {3, C}), ml).has_value());
  } else {
    EXPECT_FALSE(h.Step(3, Tensor::Zeros(DType::kF32, {0, C}), ml).has_value());  // exactly L_s rows
  }
}

INSTANTIATE_TEST_SUITE_P(Modes, ReasonerAblation,
                         ::testing::Values(MemoryConsumer::kPolicySide, MemoryConsumer::kRawRetrieval),
                         [](const auto& info) { return std::string(MemoryConsumerName(info.param)); });

TEST(ReasonerWeaver, MemoryFieldsOfActionTokensAreEmpty) {
  testing::EngineFixture fx;
  fx.Load();
  weights::Checkpoint ckpt;
  ckpt.config = fx.cfg;
  ASSERT_TRUE(weights::SafeTensors::Open(testing::FixtureDir() + "/model.safetensors", &ckpt.weights).ok());
  Harness h;
  h.Create(ckpt, fx);
  auto a = h.Step(0, service::MatToTensor(fx.Gold("m_short")), service::MatToTensor(fx.Gold("m_long")));
  ASSERT_TRUE(a.has_value()) << (h.errors.empty() ? "" : h.errors[0].ToString());
  nn::Mat z;
  service::TensorToMat(a->action_tokens, &z);
  EXPECT_LE(nn::MaxAbsDiff(z, fx.Gold("z_action")), 1e-4f);  // memory woven in (eq. 9)
  const Tensor empty = Tensor::Zeros(DType::kF32, {0, static_cast<uint32_t>(fx.cfg.llm.hidden)});
  EXPECT_TRUE(a->memory_short == empty);
  EXPECT_TRUE(a->memory_long == empty);
}

}  // namespace
}  // namespace lamem::reasoner

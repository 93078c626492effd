// ReasonerStage under the Table-4 ablations (memory.consumer policy_side /
// raw_retrieval): S_t is woven without memory tokens (Z_action equals the
// reference weaver without memory, eq. 9), the MemoryTokens' tensors travel
// on unchanged in ActionTokens.memory_short / memory_long, and their shapes
// are checked (common/model/memory_conditioning.h). Under the weaver the new
// fields are [0 x C]. Under weaver_raw the retrieved units (k per vault as
// the vaults fill) are woven in place of M_short / M_long: Z_action equals
// the reference weaver over them (tests/fixtures/ablation/weaver_raw).
// EncodedObservation.state_tokens must have the rows the config declares.
// Repeated MemoryTokens (memory replicas each answer) are ignored.
#include <gtest/gtest.h>

#include <optional>
#include <vector>

#include "common/service/tensor_mat.h"
#include "services/action_expert/test/ablation_fixture.h"
#include "services/reasoner/reasoner_stage.h"
#include "services/reasoner/weaver.h"
#include "tests/support/samples.h"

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
    // s_t as the encoder sends it: one row with a state, none without.
    encoded.state_tokens = ckpt.config.StateDim() > 0 ? testing::MakeTensor(17, 1, static_cast<uint32_t>(fx.cfg.llm.hidden))
                                                       : Tensor::Zeros(DType::kF32, {0, static_cast<uint32_t>(fx.cfg.llm.hidden)});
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

class ReasonerWeaverRaw : public ::testing::Test {
 protected:
  void SetUp() override {
    fx.Load(MemoryConsumer::kWeaverRaw);
    if (HasFatalFailure()) return;
    h.Create(fx.ckpt, fx.engine);
  }
  Tensor Rows(const std::string& c, const char* which) { return service::MatToTensor(fx.Rows(c, which)); }
  testing::AblationFixture fx;
  Harness h;
};

TEST_F(ReasonerWeaverRaw, WeavesTheRetrievedUnitsAsTheVaultsFill) {
  const Tensor empty = Tensor::Zeros(DType::kF32, {0, static_cast<uint32_t>(fx.cfg.llm.hidden)});
  int32_t t = 0;
  for (const char* c : {"empty", "partial", "short_only", "full"}) {
    auto a = h.Step(t++, Rows(c, "short"), Rows(c, "long"));
    ASSERT_TRUE(a.has_value()) << c << ": " << (h.errors.empty() ? "" : h.errors[0].ToString());
    nn::Mat z;
    service::TensorToMat(a->action_tokens, &z);
    EXPECT_LE(nn::MaxAbsDiff(z, fx.Gold(std::string(c) + ".z_action")), 1e-4f) << c;
    EXPECT_TRUE(a->memory_short == empty) << c;  // nothing goes on to the action expert
    EXPECT_TRUE(a->memory_long == empty) << c;
  }
  // The units move Z_action: the full case differs from no memory at all.
  EXPECT_GT(nn::MaxAbsDiff(fx.Gold("full.z_action"), fx.Gold("empty.z_action")), 1e-2f);
}

TEST_F(ReasonerWeaverRaw, PartialOrTooManyUnitsAreRefusedByName) {
  const uint32_t C = static_cast<uint32_t>(fx.cfg.llm.hidden);
  const uint32_t n_s = static_cast<uint32_t>(fx.cfg.memory.n_short_tokens);
  const uint32_t k = static_cast<uint32_t>(fx.cfg.memory.top_k);
  const Tensor ml = Rows("full", "long");
  for (uint32_t rows : {n_s - 1, (k + 1) * n_s}) {
    EXPECT_FALSE(h.Step(static_cast<int32_t>(rows), Tensor::Zeros(DType::kF32, {rows, C}), ml).has_value()) << rows;
    ASSERT_FALSE(h.errors.empty()) << rows;
    EXPECT_NE(h.errors[0].message().find("memory_short"), std::string::npos) << h.errors[0].message();
  }
  Tensor nan = Rows("full", "short");
  nan.f32()[3] = NAN;
  EXPECT_FALSE(h.Step(100, nan, ml).has_value());
  ASSERT_FALSE(h.errors.empty());
  EXPECT_EQ(h.errors[0].code(), ErrorCode::kNonFinite);
  // The episode goes on: a good step after the bad ones is answered.
  EXPECT_TRUE(h.Step(101, Rows("full", "short"), ml).has_value());
}

TEST_F(ReasonerWeaverRaw, ParameterCountAndSequenceLength) {
  ModelConfig tiny;
  const char* src = std::getenv("LAMEM_SOURCE_DIR");
  ASSERT_TRUE(LoadConfig(std::string(src ? src : ".") + "/configs/tiny.json", &tiny).ok());
  tiny.memory.consumer = MemoryConsumer::kWeaverRaw;
  EXPECT_EQ(ParameterCount(tiny).total, fx.tiny_parameters);  // no condenser, no policy_memory
  const auto& m = tiny.memory;
  EXPECT_EQ(tiny.NumMemoryTokens(), m.top_k * (m.n_short_tokens + tiny.llm.n_action_queries));
  EXPECT_EQ(tiny.SequenceLength(10), 10 + tiny.NumMemoryTokens() + tiny.NumPatches() + tiny.llm.n_action_queries);
}

// The weaver consumer on the engine fixture's checkpoint, with a Harness.
class WeaverStage : public ::testing::Test {
 protected:
  void SetUp() override {
    fx.Load();
    ckpt.config = fx.cfg;
    ASSERT_TRUE(weights::SafeTensors::Open(testing::FixtureDir() + "/model.safetensors", &ckpt.weights).ok());
    h.Create(ckpt, fx);
  }
  testing::EngineFixture fx;
  weights::Checkpoint ckpt;
  Harness h;
};

TEST_F(WeaverStage, MemoryFieldsOfActionTokensAreEmpty) {
  auto a = h.Step(0, service::MatToTensor(fx.Gold("m_short")), service::MatToTensor(fx.Gold("m_long")));
  ASSERT_TRUE(a.has_value()) << (h.errors.empty() ? "" : h.errors[0].ToString());
  nn::Mat z;
  service::TensorToMat(a->action_tokens, &z);
  EXPECT_LE(nn::MaxAbsDiff(z, fx.Gold("z_action")), 1e-4f);  // memory woven in (eq. 9)
  const Tensor empty = Tensor::Zeros(DType::kF32, {0, static_cast<uint32_t>(fx.cfg.llm.hidden)});
  EXPECT_TRUE(a->memory_short == empty);
  EXPECT_TRUE(a->memory_long == empty);
}

// EncodedObservation.state_tokens must have the rows the checkpoint
// declares: none without a state, one with; s_t then reaches Z_action.
TEST(ReasonerWeaver, StateTokenRowsFollowTheConfig) {
  testing::EngineFixture fx;
  fx.Load();
  const uint32_t C = static_cast<uint32_t>(fx.cfg.llm.hidden);
  const Tensor ms = service::MatToTensor(fx.Gold("m_short")), ml = service::MatToTensor(fx.Gold("m_long"));
  weights::Checkpoint plain;
  plain.config = fx.cfg;
  ASSERT_TRUE(weights::SafeTensors::Open(testing::FixtureDir() + "/model.safetensors", &plain.weights).ok());
  Harness h;
  h.Create(plain, fx);
  h.encoded.state_tokens = testing::MakeTensor(17, 1, C);
  EXPECT_FALSE(h.Step(0, ms, ml).has_value());
  ASSERT_EQ(h.errors.size(), 1u);
  EXPECT_EQ(h.errors[0].code(), ErrorCode::kInvalidArgument);
  EXPECT_NE(h.errors[0].message().find("state_tokens"), std::string::npos) << h.errors[0].message();
  EXPECT_NE(h.errors[0].message().find("declares no state"), std::string::npos) << h.errors[0].message();

  weights::Checkpoint with_state;
  with_state.config = fx.cfg;
  with_state.config.state.names = {"ee_x", "ee_y", "ee_z", "gripper_width"};
  with_state.config.state.units = {"m", "m", "m", "m"};
  ASSERT_TRUE(weights::SafeTensors::Open(testing::FixtureDir() + "/model.safetensors", &with_state.weights).ok());
  Harness hs;
  hs.Create(with_state, fx);
  auto a = hs.Step(0, ms, ml);
  ASSERT_TRUE(a.has_value()) << (hs.errors.empty() ? "" : hs.errors[0].ToString());
  nn::Mat z;
  service::TensorToMat(a->action_tokens, &z);
  // The token is woven in: Z_action moves away from the sequence without it.
  EXPECT_GT(nn::MaxAbsDiff(z, fx.Gold("z_action")), 1e-4f);
  for (uint32_t rows : {0u, 2u}) {
    hs.encoded.state_tokens = testing::MakeTensor(17, rows, C);
    EXPECT_FALSE(hs.Step(static_cast<int32_t>(1 + rows), ms, ml).has_value()) << rows;
    ASSERT_EQ(hs.errors.size(), 1u) << rows;
    EXPECT_NE(hs.errors[0].message().find("state_tokens.shape[0]"), std::string::npos) << hs.errors[0].message();
    EXPECT_NE(hs.errors[0].message().find("state of 4 values"), std::string::npos) << hs.errors[0].message();
  }
}

// Memory replicas answer every read, each with the same MemoryTokens: the
// first one (before or after the EncodedObservation) is used, the repeats
// emit nothing and fail nothing, and a repeat of the EncodedObservation is
// answered from the cache with the same tokens.
TEST_F(WeaverStage, RepeatedMemoryTokensFromReplicasAreIgnored) {
  const Tensor ms = service::MatToTensor(fx.Gold("m_short")), ml = service::MatToTensor(fx.Gold("m_long"));
  auto memory = [&](int32_t t) {
    msg::MemoryTokens m;
    m.episode_id = h.encoded.episode_id;
    m.step = t;
    m.memory_short = ms;
    m.memory_long = ml;
    return m;
  };
  auto first = h.Step(0, ms, ml);  // replica A's MemoryTokens, then the EncodedObservation
  ASSERT_TRUE(first.has_value());
  h.stage->OnMemory(memory(0));  // replica B's, later
  EXPECT_TRUE(h.out.size() == 1 && h.errors.empty());
  // Step 1: both replicas' tokens arrive before the EncodedObservation.
  h.out.clear();
  h.stage->OnMemory(memory(1));
  h.stage->OnMemory(memory(1));
  msg::EncodedObservation e = h.encoded;
  e.step = 1;
  h.stage->OnEncoded(msg::EncodedObservation(e));
  ASSERT_EQ(h.out.size(), 1u);
  h.stage->OnEncoded(std::move(e));  // the robot's retry: the cached answer again
  ASSERT_EQ(h.out.size(), 2u);
  EXPECT_TRUE(h.out[0] == h.out[1]);
  h.stage->Tick(ReasonerStage::Clock::now() + std::chrono::seconds(5));  // nothing left waiting to fail
  EXPECT_TRUE(h.errors.empty()) << h.errors[0].ToString();
}

}  // namespace
}  // namespace lamem::reasoner

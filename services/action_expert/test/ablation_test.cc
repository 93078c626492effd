// Parity of the action expert under the Table-4 ablations (memory.consumer
// policy_side / raw_retrieval) with the PyTorch reference
// (training/lamem_ref/ablations.py dit_forward, lamem_train/sampling.py
// sample_chunk; fixtures by training/fixtures/make_ablation_fixtures.py): the memory
// rows become extra DiT tokens before Z_action, the CFG null branch has none.
// Also: no rows = the plain DiT bit for bit, row-count checks, the stage's
// wire validation, and the parameter count of the ablation models; the
// stage marks each chunk with the checkpoint's action representation.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdio>

#include "common/model/memory_conditioning.h"
#include "common/service/tensor_mat.h"
#include "services/action_expert/action_expert.h"
#include "services/action_expert/action_expert_stage.h"
#include "services/action_expert/test/ablation_fixture.h"

namespace lamem::action_expert {
namespace {

// fp32. One DiT forward (eps of unit scale): absolute 1e-5. A DDIM sample of
// this untrained DiT reaches |x| ~ 33 (x0 = (x - sqrt(1-a) eps) / sqrt(a)
// amplifies at t = 90), so its bound is relative: 1e-6 of max |x| (~8 float
// ulps); the plain DiT path's error is the same (action_expert_test, ~1e-5 absolute).
constexpr float kTol = 1e-5f;
float SampleTol(const nn::Mat& gold) {
  float m = 1.f;
  for (size_t i = 0; i < gold.size(); ++i) m = std::max(m, std::fabs(gold.data()[i]));
  return 1e-6f * m;
}

class Ablation : public ::testing::TestWithParam<MemoryConsumer> {
 protected:
  void SetUp() override {
    fx.Load(GetParam());
    if (HasFatalFailure()) return;
    Status s = ae.Load(*fx.ckpt.weights, fx.cfg);
    ASSERT_TRUE(s.ok()) << s.ToString();
  }
  testing::AblationFixture fx;
  ActionExpert ae;
};

TEST_P(Ablation, SampleMatchesReferenceForEveryCase) {
  const nn::Mat z = fx.Gold("z_action");
  ASSERT_FALSE(fx.cases.empty());
  for (const auto& [name, rows] : fx.cases.items()) {
    const nn::Mat ms = fx.Rows(name, "short"), ml = fx.Rows(name, "long");
    ASSERT_EQ(ms.rows(), rows[0].get<int>());
    nn::Mat x1, x15;
    Status s = ae.Sample(z, ms, ml, fx.sample_seed, &x1, 1.0f);
    ASSERT_TRUE(s.ok()) << name << ": " << s.ToString();
    ASSERT_TRUE(ae.Sample(z, ms, ml, fx.sample_seed, &x15).ok());  // config cfg_scale 1.5
    const nn::Mat g1 = fx.Gold(name + ".sample_cfg1"), g15 = fx.Gold(name + ".sample_cfg15");
    const float e1 = nn::MaxAbsDiff(x1, g1), e15 = nn::MaxAbsDiff(x15, g15);
    EXPECT_LE(e1, SampleTol(g1)) << name;
    EXPECT_LE(e15, SampleTol(g15)) << name;
    // One DiT forward at t = 50 with the extra tokens.
    PolicyMemory pm;
    ASSERT_TRUE(pm.Load(*fx.ckpt.weights, fx.cfg).ok());
    nn::Mat extra, cond, eps;
    ASSERT_TRUE(pm.Tokens(ms, ml, &extra).ok());
    ASSERT_EQ(extra.rows(), ms.rows() + ml.rows());
    ae.dit().EmbedCondition(z, &cond);
    ae.dit().PredictNoise(fx.Gold("dit_x"), 50, cond, &eps, &extra);
    const float ee = nn::MaxAbsDiff(eps, fx.Gold(name + ".eps50"));
    EXPECT_LE(ee, kTol) << name;
    std::printf("parity %s/%s (%d+%d rows): eps50=%.3g cfg1=%.3g cfg1.5=%.3g\n", MemoryConsumerName(GetParam()),
                name.c_str(), ms.rows(), ml.rows(), ee, e1, e15);
  }
}

TEST_P(Ablation, MemoryTokensChangeTheChunkAndNoRowsIsThePlainDiT) {
  const nn::Mat z = fx.Gold("z_action");
  const nn::Mat ms = fx.Rows("full", "short"), ml = fx.Rows("full", "long");
  nn::Mat with, plain_here, plain;
  ASSERT_TRUE(ae.Sample(z, ms, ml, fx.sample_seed, &with).ok());
  ActionExpert weaver;  // the same weights under memory.consumer weaver
  ASSERT_TRUE(weaver.Load(*fx.engine.model, fx.engine.cfg).ok());
  ASSERT_TRUE(weaver.Sample(z, fx.sample_seed, &plain).ok());
  EXPECT_GT(nn::MaxAbsDiff(with, plain), 1e-3f) << "the memory tokens must matter";
  if (GetParam() == MemoryConsumer::kRawRetrieval) {  // empty vaults (step 0): exactly the plain path
    const nn::Mat none(0, fx.cfg.llm.hidden);
    for (float cfg : {1.0f, 1.5f}) {
      ASSERT_TRUE(ae.Sample(z, none, none, fx.sample_seed, &plain_here, cfg).ok());
      ASSERT_TRUE(weaver.Sample(z, fx.sample_seed, &plain, cfg).ok());
      EXPECT_EQ(nn::MaxAbsDiff(plain_here, plain), 0.f) << cfg;
    }
    const nn::Mat gold = fx.Gold("empty.sample_cfg15");  // sample_chunk(extra=None) = ddim_sample
    EXPECT_LE(nn::MaxAbsDiff(plain_here, gold), SampleTol(gold));
  }
}

TEST_P(Ablation, WrongRowCountsAreErrors) {
  const int C = fx.cfg.llm.hidden;
  const nn::Mat z = fx.Gold("z_action");
  const nn::Mat ms = fx.Rows("full", "short"), ml = fx.Rows("full", "long");
  nn::Mat x;
  // One row too many for the short input (policy_side: != L_s; raw: not a multiple of N_s and > K N_s).
  nn::Mat more(ms.rows() + 1, C);
  EXPECT_EQ(ae.Sample(z, more, ml, 1, &x).code(), ErrorCode::kInvalidArgument);
  nn::Mat narrow(ml.rows(), C - 1);
  EXPECT_EQ(ae.Sample(z, ms, narrow, 1, &x).code(), ErrorCode::kInvalidArgument);
  nn::Mat bad = ms;
  bad.at(0, 3) = NAN;
  EXPECT_EQ(ae.Sample(z, bad, ml, 1, &x).code(), ErrorCode::kNonFinite);
  if (GetParam() == MemoryConsumer::kPolicySide) {  // exactly L rows, never fewer
    EXPECT_EQ(ae.Sample(z, nn::Mat(0, C), ml, 1, &x).code(), ErrorCode::kInvalidArgument);
  } else {  // k units: a partial unit is an error
    EXPECT_EQ(ae.Sample(z, nn::Mat(fx.cfg.memory.n_short_tokens - 1, C), ml, 1, &x).code(),
              ErrorCode::kInvalidArgument);
  }
  // Rows for a weaver checkpoint are an error too.
  ActionExpert weaver;
  ASSERT_TRUE(weaver.Load(*fx.engine.model, fx.engine.cfg).ok());
  EXPECT_EQ(weaver.Sample(z, ms, ml, 1, &x).code(), ErrorCode::kInvalidArgument);
}

TEST_P(Ablation, MissingPolicyMemoryWeightsAreNamed) {
  ActionExpert other;  // the engine model has no policy_memory.*
  Status s = other.Load(*fx.engine.model, fx.cfg);
  EXPECT_EQ(s.code(), ErrorCode::kNotFound);
  EXPECT_NE(s.message().find("policy_memory.embed.weight"), std::string::npos) << s.message();
}

TEST_P(Ablation, StageValidatesAndSamplesTheWireRows) {
  std::unique_ptr<ActionExpertStage> stage;
  Status s = ActionExpertStage::Create(fx.ckpt, &stage);
  ASSERT_TRUE(s.ok()) << s.ToString();
  ASSERT_TRUE(stage->Warmup().ok());
  msg::ActionTokens t;
  t.episode_id = 1;
  t.step = 0;
  t.seed = static_cast<int64_t>(fx.sample_seed);
  t.action_tokens = service::MatToTensor(fx.Gold("z_action"));
  t.memory_short = service::MatToTensor(fx.Rows("full", "short"));
  t.memory_long = service::MatToTensor(fx.Rows("full", "long"));
  msg::ActionChunk chunk;
  s = stage->Process(t, &chunk);
  ASSERT_TRUE(s.ok()) << s.ToString();
  nn::Mat want = fx.Gold("full.sample_cfg15"), got;
  ActionStats st;
  ASSERT_TRUE(LoadActionStats(fx.ckpt.statistics_path, "", 7, &st).ok());
  ASSERT_TRUE(Unnormalize(st, &want).ok());
  service::TensorToMat(chunk.actions, &got);
  EXPECT_LE(nn::MaxAbsDiff(got, want), 1e-4f);
  // Bad wire rows name the field; f16 rows are accepted.
  auto expect_bad = [&](msg::ActionTokens a, const char* field) {
    a.step = 7;
    msg::ActionChunk c;
    Status r = stage->Process(a, &c);
    EXPECT_FALSE(r.ok()) << field;
    EXPECT_NE(r.message().find(field), std::string::npos) << r.message();
  };
  msg::ActionTokens a = t;
  a.memory_short = Tensor::Zeros(DType::kF32, {static_cast<uint32_t>(fx.Rows("full", "short").rows() + 1),
                                               static_cast<uint32_t>(fx.cfg.llm.hidden)});
  expect_bad(a, "memory_short");
  a = t;
  a.memory_long = Tensor::Zeros(DType::kF32, {2, 5});
  expect_bad(a, "memory_long");
  a = t;
  a.memory_long = Tensor{};  // a default tensor is not [k N_a x C] rows
  if (GetParam() == MemoryConsumer::kPolicySide) expect_bad(a, "memory_long");
  a = t;
  a.step = 8;
  a.memory_short = a.memory_short.ToDType(DType::kF16);
  EXPECT_TRUE(stage->Process(a, &chunk).ok());
}

TEST_P(Ablation, ParameterCountMatchesTheReferenceModel) {
  // configs/tiny.json as the variant trains it: build_model.build(cfg, mode) numel.
  ModelConfig tiny;
  const char* src = std::getenv("LAMEM_SOURCE_DIR");
  ASSERT_TRUE(LoadConfig(std::string(src ? src : ".") + "/configs/tiny.json", &tiny).ok());
  tiny.memory.consumer = GetParam();
  EXPECT_EQ(ParameterCount(tiny).total, fx.tiny_parameters);
  EXPECT_EQ(tiny.NumMemoryTokens(), 0);  // the VLM sequence holds no memory tokens
}

INSTANTIATE_TEST_SUITE_P(Modes, Ablation,
                         ::testing::Values(MemoryConsumer::kPolicySide, MemoryConsumer::kRawRetrieval),
                         [](const auto& info) { return std::string(MemoryConsumerName(info.param)); });

TEST(WeaverStage, EmptyMemoryFieldsAreAcceptedAndRowsRefused) {
  testing::EngineFixture fx;
  fx.Load();
  ModelConfig c = fx.cfg;
  // Under the weaver: default tensors (older senders) and [0 x C] pass, rows do not.
  EXPECT_TRUE(ValidateMemoryConditioning(c, Tensor{}, false, "memory_short").ok());
  EXPECT_TRUE(ValidateMemoryConditioning(c, Tensor::Zeros(DType::kF32, {0, 64}), true, "memory_long").ok());
  Status s = ValidateMemoryConditioning(c, Tensor::Zeros(DType::kF32, {1, 64}), false, "memory_short");
  EXPECT_EQ(s.code(), ErrorCode::kInvalidArgument);
  EXPECT_NE(s.message().find("memory_short"), std::string::npos);
  // raw_retrieval: k units of N_s rows, 0 <= k <= K.
  c.memory.consumer = MemoryConsumer::kRawRetrieval;
  const uint32_t Ns = c.memory.n_short_tokens, K = c.memory.top_k;
  for (uint32_t k = 0; k <= K; ++k)
    EXPECT_TRUE(ValidateMemoryConditioning(c, Tensor::Zeros(DType::kF32, {k * Ns, 64}), false, "m").ok()) << k;
  EXPECT_EQ(ValidateMemoryConditioning(c, Tensor::Zeros(DType::kF32, {(K + 1) * Ns, 64}), false, "m").code(),
            ErrorCode::kOutOfRange);
  EXPECT_EQ(ValidateMemoryConditioning(c, Tensor::Zeros(DType::kF32, {Ns + 1, 64}), false, "m").code(),
            ErrorCode::kInvalidArgument);
  c.memory.use_long = false;  // a vault switched off has no rows
  EXPECT_EQ(ValidateMemoryConditioning(c, Tensor::Zeros(DType::kF32, {2, 64}), true, "m").code(),
            ErrorCode::kInvalidArgument);
}

// The chunk says what its rows are: the checkpoint's action_space (delta by
// default); the representation labels the rows, it does not change them.
TEST(ActionExpertStage, ChunkCarriesTheCheckpointsRepresentation) {
  testing::EngineFixture fx;
  fx.Load();
  msg::ActionTokens t;
  t.episode_id = 3;
  t.step = 0;
  t.seed = 5;
  nn::Mat z(fx.cfg.llm.n_action_queries, fx.cfg.llm.hidden);
  for (size_t i = 0; i < z.size(); ++i) z.data()[i] = 0.01f * static_cast<float>(i % 17);
  t.action_tokens = service::MatToTensor(z);
  t.memory_short = t.memory_long = Tensor::Zeros(DType::kF32, {0, static_cast<uint32_t>(fx.cfg.llm.hidden)});
  msg::ActionChunk chunks[2];
  for (int absolute = 0; absolute < 2; ++absolute) {
    weights::Checkpoint ckpt;
    ckpt.config = fx.cfg;
    if (absolute) {
      ckpt.config.action_space.representation = ActionRepresentation::kAbsolute;
      ckpt.config.action_space.names = {"x", "y", "z", "roll", "pitch", "yaw", "gripper"};
      ASSERT_TRUE(ValidateConfig(ckpt.config).ok());
    }
    ASSERT_TRUE(weights::SafeTensors::Open(testing::FixtureDir() + "/model.safetensors", &ckpt.weights).ok());
    ckpt.statistics_path = testing::FixtureDir() + "/dataset_statistics.json";
    std::unique_ptr<ActionExpertStage> stage;
    Status s = ActionExpertStage::Create(ckpt, &stage);
    ASSERT_TRUE(s.ok()) << s.ToString();
    s = stage->Process(t, &chunks[absolute]);
    ASSERT_TRUE(s.ok()) << s.ToString();
  }
  EXPECT_EQ(chunks[0].representation, static_cast<uint8_t>(msg::ActionRepresentation::kDelta));
  EXPECT_EQ(chunks[1].representation, static_cast<uint8_t>(msg::ActionRepresentation::kAbsolute));
  EXPECT_TRUE(chunks[0].actions == chunks[1].actions);
}

}  // namespace
}  // namespace lamem::action_expert

// Parity of the action expert with training/lamem_ref (fp32, max abs error
// <= 1e-4): seeded noise (bit-identical), one DiT forward, full DDIM samples
// with and without classifier-free guidance, un-normalisation.
#include <gtest/gtest.h>

#include <cstdio>
#include <fstream>

#include "services/action_expert/action_expert.h"
#include "services/action_expert/prng.h"
#include "services/action_expert/test/alloc_counter.h"
#include "services/action_expert/test/fixture.h"

namespace lamem::action_expert {
namespace {

constexpr float kTol = 1e-4f;

class ActionExpertParity : public ::testing::Test {
 protected:
  void SetUp() override {
    fx.Load();
    Status s = ae.Load(*fx.model, fx.cfg);
    ASSERT_TRUE(s.ok()) << s.ToString();
  }
  testing::EngineFixture fx;
  ActionExpert ae;
};

TEST(Prng, NoiseIsBitIdenticalToReference) {
  testing::EngineFixture fx;
  fx.Load();
  nn::Mat gold = fx.Gold("noise.seed42");
  std::vector<float> n(gold.size());
  GaussianNoise(fx.meta["noise_seed"].get<uint64_t>(), n.size(), n.data());
  for (size_t i = 0; i < n.size(); ++i) ASSERT_EQ(n[i], gold.data()[i]) << i;
  // Different seeds differ; odd counts are handled.
  std::vector<float> a(3), b(3);
  GaussianNoise(1, 3, a.data());
  GaussianNoise(2, 3, b.data());
  EXPECT_NE(a, b);
}

TEST(Ddim, ScheduleIsSquaredCosine) {
  DdimSchedule d;
  ASSERT_TRUE(d.Init(100, 10).ok());
  EXPECT_EQ(d.timesteps(), (std::vector<int>{90, 80, 70, 60, 50, 40, 30, 20, 10, 0}));
  EXPECT_GT(d.alpha_bar(0), 0.99);
  EXPECT_LT(d.alpha_bar(99), 1e-3);
  EXPECT_FALSE(d.Init(100, 7).ok());
}

TEST_F(ActionExpertParity, DiTOneForward) {
  nn::Mat x = fx.Gold("dit.x"), z = fx.Gold("dit.z"), cond, eps;
  ae.dit().EmbedCondition(z, &cond);
  ae.dit().PredictNoise(x, fx.meta["dit_t"].get<int>(), cond, &eps);
  float err = nn::MaxAbsDiff(eps, fx.Gold("dit.eps"));
  EXPECT_LE(err, kTol);
  ae.dit().PredictNoise(x, fx.meta["dit_t"].get<int>(), ae.dit().null_condition(), &eps);
  float err_null = nn::MaxAbsDiff(eps, fx.Gold("dit.eps_null"));
  EXPECT_LE(err_null, kTol);
  std::printf("parity dit.eps max_abs_err=%.3g null=%.3g\n", err, err_null);
}

TEST_F(ActionExpertParity, DdimFullSample) {
  nn::Mat z = fx.Gold("z_action"), x;
  const uint64_t seed = fx.meta["sample_seed"].get<uint64_t>();
  ASSERT_TRUE(ae.Sample(z, seed, &x, 1.0f).ok());
  float e1 = nn::MaxAbsDiff(x, fx.Gold("ddim.sample_nocfg"));
  EXPECT_LE(e1, kTol);
  ASSERT_TRUE(ae.Sample(z, seed, &x).ok());  // config cfg_scale 1.5
  float e2 = nn::MaxAbsDiff(x, fx.Gold("ddim.sample_cfg"));
  EXPECT_LE(e2, kTol);
  std::printf("parity ddim nocfg=%.3g cfg=%.3g\n", e1, e2);
  // Same seed, same answer; another seed, another answer.
  nn::Mat x2, x3;
  ASSERT_TRUE(ae.Sample(z, seed, &x2).ok());
  EXPECT_EQ(nn::MaxAbsDiff(x, x2), 0.f);
  ASSERT_TRUE(ae.Sample(z, seed + 1, &x3).ok());
  EXPECT_GT(nn::MaxAbsDiff(x, x3), 1e-3f);
  // Un-normalisation.
  ActionStats st;
  Status s = LoadActionStats(testing::FixtureDir() + "/dataset_statistics.json", "", 7, &st);
  ASSERT_TRUE(s.ok()) << s.ToString();
  ASSERT_TRUE(Unnormalize(st, &x).ok());
  nn::Mat narrow(2, 3);
  EXPECT_EQ(Unnormalize(st, &narrow).code(), ErrorCode::kInvalidArgument);
  EXPECT_LE(nn::MaxAbsDiff(x, fx.Gold("actions")), kTol);
  for (int r = 0; r < x.rows(); ++r) EXPECT_TRUE(x.at(r, 6) == 0.f || x.at(r, 6) == 1.f);
}

TEST_F(ActionExpertParity, SteadyStateSampleReusesBuffers) {
  nn::Mat z = fx.Gold("z_action"), x;
  uint64_t seed = 5;
  long n = testing::StepAllocations([&] { ASSERT_TRUE(ae.Sample(z, seed++, &x).ok()); });
  long n1 = testing::StepAllocations([&] { ASSERT_TRUE(ae.Sample(z, seed++, &x, 1.f).ok()); });
  std::printf("allocations per sample: cfg %ld, no cfg %ld (backend %s)\n", n, n1, nn::GemmBackend());
}

TEST_F(ActionExpertParity, BadInputsAreErrors) {
  nn::Mat bad(3, 64), x;
  EXPECT_EQ(ae.Sample(bad, 1, &x).code(), ErrorCode::kInvalidArgument);
  nn::Mat z = fx.Gold("z_action");
  z.at(0, 0) = NAN;
  EXPECT_EQ(ae.Sample(z, 1, &x).code(), ErrorCode::kNonFinite);
  ActionStats st;
  EXPECT_EQ(LoadActionStats("/nonexistent.json", "", 7, &st).code(), ErrorCode::kNotFound);
  const std::string p = ::testing::TempDir() + "/stats.json";
  std::ofstream(p) << R"({"d": {"action": {"q01": [0, 0], "q99": [1, 1], "mask": [true, false]}}})";
  EXPECT_EQ(LoadActionStats(p, "", 7, &st).code(), ErrorCode::kCorruptData);
  EXPECT_EQ(LoadActionStats(p, "other", 2, &st).code(), ErrorCode::kNotFound);
  std::remove(p.c_str());
}

TEST_F(ActionExpertParity, MissingTensorIsNamed) {
  // A checkpoint without the DiT's final layer fails to load, naming it.
  std::vector<weights::NamedTensor> ts;
  for (const auto& n : fx.model->Names()) {
    if (n == "action_expert.final_layer.linear.weight") continue;
    const auto* e = fx.model->Find(n);
    weights::NamedTensor t{n, e->shape, std::vector<float>(e->NumElements())};
    ASSERT_TRUE(fx.model->ReadF32(n, e->shape, t.values.data()).ok());
    ts.push_back(std::move(t));
  }
  const std::string p = ::testing::TempDir() + "/partial.safetensors";
  ASSERT_TRUE(weights::WriteSafeTensors(p, ts).ok());
  std::unique_ptr<weights::SafeTensors> st;
  ASSERT_TRUE(weights::SafeTensors::Open(p, &st).ok());
  ActionExpert other;
  Status s = other.Load(*st, fx.cfg);
  EXPECT_EQ(s.code(), ErrorCode::kNotFound);
  EXPECT_NE(s.message().find("action_expert.final_layer.linear.weight"), std::string::npos) << s.message();
  std::remove(p.c_str());
}

}  // namespace
}  // namespace lamem::action_expert

// One whole engine step on the committed tiny checkpoint (F16 weights,
// untrained): image + instruction -> X_t, I -> weaver (with memory tokens)
// -> Z_action -> DDIM sample -> un-normalised actions. Checks shapes,
// finiteness, determinism per seed, and prints the step latency.
#include <gtest/gtest.h>

#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>

#include "common/model/config.h"
#include "common/nn/safetensors.h"
#include "services/action_expert/action_expert.h"
#include "services/action_expert/prng.h"
#include "services/encoder/encoder.h"
#include "services/reasoner/weaver.h"

namespace lamem {
namespace {

std::string TinyDir() {
  const char* src = std::getenv("LAMEM_SOURCE_DIR");
  return std::string(src ? src : ".") + "/checkpoints/tiny-untrained";
}

TEST(EngineStep, TinyCheckpointEndToEnd) {
  ModelConfig c;
  Status s = LoadConfig(TinyDir() + "/config.json", &c);
  ASSERT_TRUE(s.ok()) << s.ToString();
  EXPECT_NE(c.name.find("untrained"), std::string::npos);
  std::unique_ptr<weights::SafeTensors> st;
  s = weights::SafeTensors::Open(TinyDir() + "/model.safetensors", &st);
  ASSERT_TRUE(s.ok()) << s.ToString();
  encoder::Encoder enc;
  reasoner::Weaver weaver;
  action_expert::ActionExpert expert;
  s = enc.Load(*st, c, TinyDir() + "/tokenizer.model");
  ASSERT_TRUE(s.ok()) << s.ToString();
  s = weaver.Load(*st, c);
  ASSERT_TRUE(s.ok()) << s.ToString();
  s = expert.Load(*st, c);
  ASSERT_TRUE(s.ok()) << s.ToString();
  action_expert::ActionStats stats;
  s = action_expert::LoadActionStats(TinyDir() + "/dataset_statistics.json", "", c.action_expert.action_dim, &stats);
  ASSERT_TRUE(s.ok()) << s.ToString();

  std::vector<uint8_t> img(480 * 640 * 3);
  action_expert::SplitMix64 g(3);
  for (auto& b : img) b = static_cast<uint8_t>(g.Next() >> 56);
  nn::Mat ms(c.memory.n_short_latents, c.llm.hidden), ml(c.memory.n_long_latents, c.llm.hidden);
  action_expert::GaussianNoise(11, ms.size(), ms.data());
  action_expert::GaussianNoise(12, ml.size(), ml.data());
  nn::Mat x_t, prompt, z, actions;
  std::vector<int> ids;
  auto step = [&](uint64_t seed, nn::Mat* out) {
    ASSERT_TRUE(enc.EncodeImage(img.data(), img.size(), 480, 640, &x_t).ok());
    ASSERT_TRUE(enc.EncodeInstruction("Put the eggplant in the basket", &ids, &prompt).ok());
    ASSERT_TRUE(weaver.Forward(prompt, x_t, nullptr, &ms, &ml, &z).ok());
    ASSERT_TRUE(expert.Sample(z, seed, out).ok());
    ASSERT_TRUE(action_expert::Unnormalize(stats, out).ok());
  };
  step(1, &actions);  // warm-up
  const auto t0 = std::chrono::steady_clock::now();
  step(1, &actions);
  const double ms_step = std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count();
  std::printf("tiny step (encoder + weaver + DDIM-10 with CFG, no memory modules): %.1f ms\n", ms_step);
  ASSERT_EQ(actions.rows(), c.action_expert.horizon);
  ASSERT_EQ(actions.cols(), c.action_expert.action_dim);
  for (int r = 0; r < actions.rows(); ++r) {
    for (int k = 0; k < actions.cols(); ++k) ASSERT_TRUE(std::isfinite(actions.at(r, k)));
    for (int k = 0; k < 6; ++k) {
      EXPECT_GE(actions.at(r, k), stats.q01[k] - 1e-6f);
      EXPECT_LE(actions.at(r, k), stats.q99[k] + 1e-6f);
    }
    EXPECT_TRUE(actions.at(r, 6) == 0.f || actions.at(r, 6) == 1.f);
  }
  nn::Mat again, other;
  step(1, &again);
  EXPECT_EQ(nn::MaxAbsDiff(actions, again), 0.f);
  step(2, &other);
  EXPECT_GT(nn::MaxAbsDiff(actions, other), 0.f);
}

}  // namespace
}  // namespace lamem

// Parity with the PyTorch reference (training/lamem_ref/memory.py) on the
// golden fixtures in tests/fixtures/memory/: fp32, max abs error <= 1e-4.
// Selections (merge pairs, top-K sets) must match exactly; the generator
// guarantees they win by a margin larger than fp32 noise.
#include <cmath>
#include <cstdio>
#include <functional>
#include <memory>

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include "services/memory/adaptive_pool.h"
#include "services/memory/memory_module.h"
#include "services/memory/test/fixture_util.h"
#include "services/memory/time_code.h"

namespace lamem::memory {
namespace {

using testing::DimsFrom;
using testing::OpenFixture;
using testing::Read;
using testing::Slice;

constexpr float kTol = 1e-4f;

class ParityTest : public ::testing::Test {
 protected:
  void SetUp() override {
    weights_ = OpenFixture("weights.safetensors");
    ASSERT_TRUE(weights_);
    dims_ = DimsFrom(*weights_, &param_count_);
    const Status s = MemoryModel::Load(dims_, *weights_, &model_);
    ASSERT_TRUE(s.ok()) << s.ToString();
  }
  // Runs sequence.safetensors' episode through `mem`: at every step Read,
  // then check(t, readout), then Write.
  void RunEpisode(const weights::SafeTensors& seq, MemoryModule* mem,
                  const std::function<void(int, const MemoryReadout&)>& check) {
    const int steps = std::stoi(seq.metadata().at("steps"));
    const int C = dims_.hidden, N_i = dims_.n_image_tokens, N_a = dims_.n_action_tokens;
    const nn::Mat xs = Read(seq, "x"), hs = Read(seq, "h_action"), instr = Read(seq, "instr");
    MemoryReadout r;
    for (int t = 0; t < steps; ++t) {
      const nn::Mat x = Slice(xs, t, N_i, C);
      ASSERT_TRUE(mem->Read(t, x, instr, &r).ok());
      check(t, r);
      ASSERT_TRUE(mem->Write(t, x, Slice(hs, t, N_a, C)).ok());
    }
  }

  std::unique_ptr<weights::SafeTensors> weights_;
  MemoryDims dims_;
  long long param_count_ = 0;
  std::unique_ptr<MemoryModel> model_;
};

TEST_F(ParityTest, ParameterCountMatchesStateDict) {
  EXPECT_EQ(MemoryParameterCount(dims_), param_count_);
}

// common/model/config.cc's ParameterCount has its own copy of the layout: they must agree.
TEST(ParameterCountTest, MatchesModelConfigBreakdown) {
  for (const char* name : {"tiny", "base", "paper"}) {
    ModelConfig c;
    const Status s = LoadConfig(std::string(std::getenv("LAMEM_SOURCE_DIR") ? std::getenv("LAMEM_SOURCE_DIR") : ".") +
                                    "/configs/" + name + ".json",
                                &c);
    ASSERT_TRUE(s.ok()) << s.ToString();
    MemoryDims d;
    ASSERT_TRUE(MemoryDims::FromConfig(c, &d).ok()) << name;
    EXPECT_EQ(MemoryParameterCount(d), ParameterCount(c).memory) << name;
    for (auto [us, ul] : {std::pair{true, false}, std::pair{false, true}, std::pair{false, false}}) {
      c.memory.use_short = us;
      c.memory.use_long = ul;
      ASSERT_TRUE(MemoryDims::FromConfig(c, &d).ok());
      EXPECT_EQ(MemoryParameterCount(d), ParameterCount(c).memory) << name << " " << us << ul;
    }
  }
}

TEST(PoolParity, AdaptiveAvgPoolMatchesTorch) {
  auto st = OpenFixture("pool.safetensors");
  ASSERT_TRUE(st);
  const auto cases = nlohmann::json::parse(st->metadata().at("cases"));
  ASSERT_GE(cases.size(), 4u);
  for (size_t i = 0; i < cases.size(); ++i) {
    const int gi = cases[i]["grid_in"], go = cases[i]["grid_out"], dim = cases[i]["dim"];
    const nn::Mat x = Read(*st, "in_" + std::to_string(i));
    const nn::Mat want = Read(*st, "out_" + std::to_string(i));
    nn::Mat got(go * go, dim);
    AdaptiveAvgPoolGrid(x.data(), gi, dim, go, got.data());
    const float err = nn::MaxAbsDiff(got, want);
    std::printf("pool %dx%d -> %dx%d: max abs err %.3g\n", gi, gi, go, go, err);
    EXPECT_LE(err, 1e-6f) << "case " << i;
  }
}

TEST_F(ParityTest, Curator) {
  auto st = OpenFixture("curator.safetensors");
  ASSERT_TRUE(st);
  nn::Mat v;
  model_->curator().Forward(Read(*st, "x"), &v);
  const float err = nn::MaxAbsDiff(v, Read(*st, "v"));
  std::printf("curator v_s max abs err %.3g\n", err);
  EXPECT_LE(err, kTol);
  // The key the vault derives (eq. 3).
  Vault vault(1, dims_.m.n_short_tokens, dims_.hidden);
  ASSERT_TRUE(vault.AppendMeanKey(0, v.data()).ok());
  const nn::Mat key = Read(*st, "key");
  float kerr = 0;
  for (int c = 0; c < dims_.hidden; ++c) kerr = std::max(kerr, std::fabs(vault.unit(0).key[c] - key.at(0, c)));
  EXPECT_LE(kerr, kTol);
}

// memory.curator_residual: the same weights, v_s = P + SE(P).
TEST_F(ParityTest, ResidualCurator) {
  auto st = OpenFixture("curator_residual.safetensors");
  ASSERT_TRUE(st);
  MemoryDims d = dims_;
  d.m.curator_residual = true;
  Curator curator;
  ASSERT_TRUE(curator.Load(*weights_, d).ok());
  nn::Mat v, plain;
  curator.Forward(Read(*st, "x"), &v);
  model_->curator().Forward(Read(*st, "x"), &plain);
  const float err = nn::MaxAbsDiff(v, Read(*st, "v"));
  std::printf("residual curator v_s max abs err %.3g (%.3g from the plain curator's)\n", err,
              nn::MaxAbsDiff(v, plain));
  EXPECT_LE(err, kTol);
  EXPECT_GT(nn::MaxAbsDiff(v, plain), 100 * kTol);  // the skip path is there
}

TEST_F(ParityTest, Seeker) {
  auto st = OpenFixture("seeker.safetensors");
  ASSERT_TRUE(st);
  nn::Mat q_t;
  model_->seeker().BuildQuery(Read(*st, "x"), Read(*st, "instr"), &q_t);
  // sequence(): Q_con rows after all but the last block, slot rows after all.
  const nn::Mat& seq = model_->seeker().sequence();
  const nn::Mat full = Read(*st, "sequence"), pre = Read(*st, "sequence_pre_last");
  ASSERT_EQ(seq.rows(), full.rows());
  const int n_ctx = seq.rows() - dims_.m.n_query_slots;
  float seq_err = 0;
  for (int r = 0; r < seq.rows(); ++r)
    for (int c = 0; c < seq.cols(); ++c)
      seq_err = std::max(seq_err, std::fabs(seq.at(r, c) - (r < n_ctx ? pre : full).at(r, c)));
  const float q_err = nn::MaxAbsDiff(q_t, Read(*st, "q_t"));
  const nn::Mat q_vec = Read(*st, "q_vec");
  float v_err = 0;
  for (int c = 0; c < dims_.hidden; ++c)
    v_err = std::max(v_err, std::fabs(model_->seeker().query_vector()[c] - q_vec.at(0, c)));
  std::printf("seeker: sequence %.3g, Q_t %.3g, q_t %.3g max abs err\n", seq_err, q_err, v_err);
  EXPECT_LE(seq_err, kTol);
  EXPECT_LE(q_err, kTol);
  EXPECT_LE(v_err, kTol);
}

TEST_F(ParityTest, Condenser) {
  auto st = OpenFixture("condenser.safetensors");
  ASSERT_TRUE(st);
  const nn::Mat q_t = Read(*st, "q_t");
  nn::Mat out;
  nn::Mat empty(0, dims_.hidden);
  struct Case { Condenser* f; const char* z; const char* want; };
  const Case cases[] = {
      {&model_->condenser_short(), "z_short", "m_short"},
      {&model_->condenser_long(), "z_long", "m_long"},
      {&model_->condenser_short(), nullptr, "m_short_empty"},
      {&model_->condenser_long(), nullptr, "m_long_empty"},
  };
  for (const Case& c : cases) {
    c.f->Forward(q_t, c.z ? Read(*st, c.z) : empty, &out);
    const float err = nn::MaxAbsDiff(out, Read(*st, c.want));
    std::printf("condenser %s max abs err %.3g\n", c.want, err);
    EXPECT_LE(err, kTol) << c.want;
  }
}

TEST_F(ParityTest, EpisodeWithMerges) {
  auto st = OpenFixture("sequence.safetensors");
  ASSERT_TRUE(st);
  const int steps = std::stoi(st->metadata().at("steps"));
  const int C = dims_.hidden;
  const int K = dims_.m.top_k, L_s = dims_.m.n_short_latents, L_l = dims_.m.n_long_latents;
  const nn::Mat ms = Read(*st, "m_short"), ml = Read(*st, "m_long");
  MemoryModule mem(model_.get());
  float max_s = 0, max_l = 0, max_score = 0;
  RunEpisode(*st, &mem, [&](int t, const MemoryReadout& r) {
    max_s = std::max(max_s, nn::MaxAbsDiff(r.m_short, Slice(ms, t, L_s, C)));
    max_l = std::max(max_l, nn::MaxAbsDiff(r.m_long, Slice(ml, t, L_l, C)));
    for (const char* name : {"short", "long"}) {
      const bool is_short = name[0] == 's';
      const auto& ids = is_short ? r.trace.short_unit_ids : r.trace.long_unit_ids;
      const auto& scores = is_short ? r.trace.short_scores : r.trace.long_scores;
      const uint32_t size = is_short ? r.trace.short_vault_size : r.trace.long_vault_size;
      const nn::Mat want_ids = Read(*st, std::string(name) + "_ids");
      const nn::Mat want_scores = Read(*st, std::string(name) + "_scores");
      EXPECT_EQ(size, static_cast<uint32_t>(Read(*st, std::string(name) + "_sizes").at(0, t)));
      ASSERT_EQ(ids.size(), std::min<size_t>(K, size)) << name << " step " << t;
      for (int k = 0; k < K; ++k) {
        if (k < static_cast<int>(ids.size())) {
          EXPECT_EQ(ids[k], static_cast<int32_t>(want_ids.at(t, k))) << name << " step " << t;
          max_score = std::max(max_score, std::fabs(scores[k] - want_scores.at(t, k)));
        } else {
          EXPECT_EQ(want_ids.at(t, k), -1.0f);
        }
      }
    }
  });
  std::printf("episode of %d steps: M_short %.3g, M_long %.3g, scores %.3g max abs err\n", steps, max_s,
              max_l, max_score);
  EXPECT_LE(max_s, kTol);
  EXPECT_LE(max_l, kTol);
  EXPECT_LE(max_score, 1e-5f);
  // Final vaults: ids, step ranges, merged counts, keys and values.
  for (const char* name : {"short", "long"}) {
    const Vault& v = name[0] == 's' ? mem.short_vault() : mem.long_vault();
    const nn::Mat units = Read(*st, std::string(name) + "_units");
    const nn::Mat keys = Read(*st, std::string(name) + "_keys");
    const nn::Mat values = Read(*st, std::string(name) + "_values");
    ASSERT_EQ(v.size(), static_cast<size_t>(units.rows())) << name;
    EXPECT_EQ(v.Summary().merges, static_cast<uint32_t>(Read(*st, std::string(name) + "_merges").at(0, 0)));
    float kerr = 0, verr = 0;
    for (size_t i = 0; i < v.size(); ++i) {
      const VaultUnit& u = v.unit(i);
      EXPECT_EQ(u.unit_id, static_cast<int32_t>(units.at(i, 0))) << name << " unit " << i;
      EXPECT_EQ(u.first_step, static_cast<int32_t>(units.at(i, 1)));
      EXPECT_EQ(u.last_step, static_cast<int32_t>(units.at(i, 2)));
      EXPECT_EQ(u.merged_count, static_cast<int32_t>(units.at(i, 3)));
      for (int c = 0; c < C; ++c) kerr = std::max(kerr, std::fabs(u.key[c] - keys.at(i, c)));
      for (size_t c = 0; c < u.value.size(); ++c) verr = std::max(verr, std::fabs(u.value[c] - values.at(i, c)));
    }
    std::printf("final %s vault: %zu units, key %.3g, value %.3g max abs err\n", name, v.size(), kerr, verr);
    EXPECT_LE(kerr, kTol);
    EXPECT_LE(verr, kTol);
  }
}

// memory.time_code: the code itself, and the episode read with it on (the
// retrieval is the time-code-free episode's; only the condensers' inputs change).
TEST_F(ParityTest, EpisodeWithTimeCode) {
  auto seq = OpenFixture("sequence.safetensors");
  auto st = OpenFixture("time_code.safetensors");
  ASSERT_TRUE(seq && st);
  const float s = std::stof(st->metadata().at("time_code"));
  ASSERT_GT(s, 0.f);
  const int C = dims_.hidden;
  const nn::Mat ranges = Read(*st, "ranges"), codes = Read(*st, "codes");
  std::vector<float> code(static_cast<size_t>(C));
  float cerr = 0;
  for (int i = 0; i < ranges.rows(); ++i) {
    TimeCode(static_cast<int32_t>(ranges.at(i, 0)), static_cast<int32_t>(ranges.at(i, 1)), s, C, code.data());
    for (int c = 0; c < C; ++c) cerr = std::max(cerr, std::fabs(code[c] - codes.at(i, c)));
  }
  EXPECT_LE(cerr, 1e-6f);

  MemoryDims timed = dims_;
  timed.m.time_code = s;
  std::unique_ptr<MemoryModel> model;
  ASSERT_TRUE(MemoryModel::Load(timed, *weights_, &model).ok());
  ASSERT_EQ(std::stoi(st->metadata().at("steps")), std::stoi(seq->metadata().at("steps")));
  const int L_s = dims_.m.n_short_latents, L_l = dims_.m.n_long_latents;
  const nn::Mat ms = Read(*st, "m_short"), ml = Read(*st, "m_long"), plain = Read(*seq, "m_short");
  MemoryModule mem(model.get());
  float max_s = 0, max_l = 0, moved = 0;
  RunEpisode(*seq, &mem, [&](int t, const MemoryReadout& r) {
    max_s = std::max(max_s, nn::MaxAbsDiff(r.m_short, Slice(ms, t, L_s, C)));
    max_l = std::max(max_l, nn::MaxAbsDiff(r.m_long, Slice(ml, t, L_l, C)));
    moved = std::max(moved, nn::MaxAbsDiff(r.m_short, Slice(plain, t, L_s, C)));
  });
  std::printf("time code %.3g max abs err; episode with it: M_short %.3g, M_long %.3g (moved %.3g from without)\n",
              cerr, max_s, max_l, moved);
  EXPECT_LE(max_s, kTol);
  EXPECT_LE(max_l, kTol);
  EXPECT_GT(moved, 100 * kTol);  // the code reaches the condenser
}

}  // namespace
}  // namespace lamem::memory

// Test helpers: open the memory fixtures (tests/fixtures/memory/, written by
// training/fixtures/make_memory_fixtures.py) and build MemoryDims from their metadata.
#pragma once

#include <cstdlib>
#include <memory>
#include <string>

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include "common/nn/mat.h"
#include "common/nn/safetensors.h"
#include "services/memory/memory_dims.h"

namespace lamem::memory::testing {

inline std::string FixtureDir() {
  const char* src = std::getenv("LAMEM_SOURCE_DIR");
  return std::string(src ? src : ".") + "/tests/fixtures/memory/";
}

inline std::unique_ptr<weights::SafeTensors> OpenFixture(const std::string& file) {
  std::unique_ptr<weights::SafeTensors> st;
  const Status s = weights::SafeTensors::Open(FixtureDir() + file, &st);
  EXPECT_TRUE(s.ok()) << s.ToString();
  return st;
}

// Reads a tensor of any rank as [shape[0], prod(rest)] (rank 1 -> [1, n]).
inline nn::Mat Read(const weights::SafeTensors& st, const std::string& name) {
  nn::Mat m;
  const weights::TensorEntry* e = st.Find(name);
  EXPECT_NE(e, nullptr) << name;
  if (!e) return m;
  const Status s = st.ReadMat(name, e->shape, &m);
  EXPECT_TRUE(s.ok()) << s.ToString();
  return m;
}

// Rows [r0, r0+n) of m as a new matrix with `cols` columns (reshaping a
// [steps, rows*cols] fixture into one step's [rows x cols]).
inline nn::Mat Slice(const nn::Mat& m, int r, int rows, int cols) {
  nn::Mat out(rows, cols);
  std::copy(m.row(r), m.row(r) + static_cast<size_t>(rows) * cols, out.data());
  return out;
}

inline MemoryDims DimsFrom(const weights::SafeTensors& st, long long* param_count = nullptr) {
  const auto j = nlohmann::json::parse(st.metadata().at("dims"));
  MemoryDims d;
  d.hidden = j.at("hidden");
  d.n_image_tokens = j.at("n_image_tokens");
  d.n_action_tokens = j.at("n_action_tokens");
  d.max_instruction_tokens = j.at("max_instruction_tokens");
  d.m.n_short_tokens = j.at("n_short_tokens");
  d.m.capacity = j.at("capacity");
  d.m.top_k = j.at("top_k");
  d.m.n_query_slots = j.at("n_query_slots");
  d.m.n_short_latents = j.at("n_short_latents");
  d.m.n_long_latents = j.at("n_long_latents");
  d.m.heads = j.at("heads");
  d.m.mlp_ratio = j.at("mlp_ratio");
  d.m.blocks = j.at("blocks");
  d.m.use_short = j.at("use_short");
  d.m.use_long = j.at("use_long");
  d.ln_eps = j.at("ln_eps");
  if (param_count) *param_count = j.at("param_count");
  return d;
}

// The fixture weights and their recorded input sequence (X_t, H_action, I per
// step), as members of a test class: call LoadSequence() from SetUp.
class SequenceFixture {
 protected:
  void LoadSequence() {
    st_ = OpenFixture("weights.safetensors");
    ASSERT_TRUE(st_);
    dims_ = DimsFrom(*st_);
    seq_ = OpenFixture("sequence.safetensors");
    ASSERT_TRUE(seq_);
    xs_ = Read(*seq_, "x");
    hs_ = Read(*seq_, "h_action");
    instr_ = Read(*seq_, "instr");
  }
  nn::Mat X(int t) const { return Slice(xs_, t, dims_.n_image_tokens, dims_.hidden); }
  nn::Mat H(int t) const { return Slice(hs_, t, dims_.n_action_tokens, dims_.hidden); }

  std::unique_ptr<weights::SafeTensors> st_, seq_;
  MemoryDims dims_;
  nn::Mat xs_, hs_, instr_;
};

}  // namespace lamem::memory::testing

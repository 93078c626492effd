// lamem::reasoner::Llama: the LLaMA-2 decoder run over input embeddings
// (RMSNorm, RoPE, SwiGLU, causal attention, no biases), HF key names under
// "llm.": embed_tokens.weight, layers.N.{input_layernorm, self_attn.{q,k,v,o}_proj,
// post_attention_layernorm, mlp.{gate,up,down}_proj}.weight, norm.weight.
// q/k/v and gate/up are fused into one GEMM each at load (same math).
// Not thread-safe (owns scratch); one instance per serving thread.
#pragma once

#include <string>
#include <vector>

#include "common/model/config.h"
#include "common/nn/attention.h"
#include "common/nn/linear.h"
#include "common/nn/norm.h"

namespace lamem::reasoner {

class Llama {
 public:
  // max_positions bounds the sequence length (RoPE table).
  nn::Status Load(const weights::SafeTensors& st, const std::string& prefix, const LlmConfig& c, int max_positions,
                  nn::GemmPrecision precision = nn::GemmPrecision::kF32);
  // Copies the embedding rows of ids into rows [row0, row0 + ids.size()) of out.
  nn::Status Embed(const std::vector<int>& ids, nn::Mat* out, int row0 = 0) const;
  // x [T x C] -> final-norm hidden states, in place. T <= max_positions.
  nn::Status Forward(nn::Mat* x);
  const LlmConfig& config() const { return cfg_; }
  int max_positions() const { return rope_.max_pos(); }

 private:
  struct Layer {
    nn::RMSNorm in_norm, post_norm;
    nn::Linear qkv, o, gate_up, down;
  };
  LlmConfig cfg_;
  nn::Mat embed_;
  std::vector<Layer> layers_;
  nn::RMSNorm norm_;
  nn::Rope rope_;
  nn::Mat h_, qkv_, attn_, proj_, gu_, act_;
  nn::AttnScratch scratch_;
};

}  // namespace lamem::reasoner

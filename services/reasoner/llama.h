// lamem::reasoner::Llama: the LLaMA-2 decoder run over input embeddings
// (RMSNorm, RoPE, SwiGLU, causal attention, no biases), HF key names under
// "llm.": embed_tokens.weight, layers.N.{input_layernorm, self_attn.{q,k,v,o}_proj,
// post_attention_layernorm, mlp.{gate,up,down}_proj}.weight, norm.weight.
// q/k/v and gate/up are fused into one GEMM each at load (same math).
// Gated memory (`gated` at Load, config memory.gate "tanh"): memory tokens
// M [P x C] run through the same layers beside the sequence x (positions
// 0..P-1 and 0..T-1), attending causally among themselves; each row of x
// attends x causally as without memory, plus tanh(g_{l,h}) times its
// attention over M (keys llm.layers.N.self_attn.memory_gate [heads]). The
// rows of x and of M go through separate GEMMs, so at g = 0 x's result is
// exactly the ungated decoder's. Mirrors training/lamem_ref/llm.py.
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
                  nn::GemmPrecision precision = nn::GemmPrecision::kF32, bool gated = false);
  // Copies the embedding rows of ids into rows [row0, row0 + ids.size()) of out.
  nn::Status Embed(const std::vector<int>& ids, nn::Mat* out, int row0 = 0) const;
  // x [T x C] -> final-norm hidden states, in place. T <= max_positions.
  // memory: the gated memory tokens [P x C] (P <= max_positions), consumed
  // as scratch; null or P = 0: none. Memory given to an ungated decoder is
  // an error.
  nn::Status Forward(nn::Mat* x, nn::Mat* memory = nullptr);
  bool gated() const { return gated_; }
  const LlmConfig& config() const { return cfg_; }
  int max_positions() const { return rope_.max_pos(); }

 private:
  struct Layer {
    nn::RMSNorm in_norm, post_norm;
    nn::Linear qkv, o, gate_up, down;
    std::vector<float> memory_gate;  // tanh(g_h), gated only
  };
  // One stream's causal self-attention: qkv = rope'd q, k, v of norm(x).
  void SelfAttention(Layer& L, const nn::Mat& x, nn::Mat* qkv, nn::Mat* attn);
  // x += o(attn).
  void Residual(Layer& L, const nn::Mat& attn, nn::Mat* x);
  void Mlp(Layer& L, nn::Mat* x);
  LlmConfig cfg_;
  bool gated_ = false;
  nn::Mat embed_;
  std::vector<Layer> layers_;
  nn::RMSNorm norm_;
  nn::Rope rope_;
  nn::Mat h_, qkv_, attn_, proj_, gu_, act_, mqkv_, mattn_, cross_;
  nn::AttnScratch scratch_;
};

}  // namespace lamem::reasoner

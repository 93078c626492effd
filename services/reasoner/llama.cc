#include "services/reasoner/llama.h"

#include <cmath>
#include <cstring>

#include "common/nn/activations.h"
#include "common/nn/fast_math.h"
#include "common/nn/safetensors.h"

namespace lamem::reasoner {

using nn::Mat;
using nn::Status;

namespace {
// Stacks the rows of a (and b, c) read from `names` into one [sum x in] weight.
Status LoadStacked(const weights::SafeTensors& st, const std::vector<std::string>& names, int out_each, int in,
                   Mat* w) {
  w->Resize(out_each * static_cast<int>(names.size()), in);
  for (size_t i = 0; i < names.size(); ++i)
    LAMEM_RETURN_IF_ERROR(st.ReadF32(names[i], {out_each, in}, w->row(static_cast<int>(i) * out_each)));
  return Status::Ok();
}
}  // namespace

Status Llama::Load(const weights::SafeTensors& st, const std::string& p, const LlmConfig& c, int max_positions,
                   nn::GemmPrecision precision, bool gated) {
  cfg_ = c;
  gated_ = gated;
  const int C = c.hidden, F = c.ffn;
  LAMEM_RETURN_IF_ERROR(st.ReadMat(p + ".embed_tokens.weight", {c.vocab, C}, &embed_));
  layers_.clear();
  layers_.resize(c.layers);
  for (int i = 0; i < c.layers; ++i) {
    const std::string l = p + ".layers." + std::to_string(i);
    Layer& L = layers_[i];
    LAMEM_RETURN_IF_ERROR(L.in_norm.Load(st, l + ".input_layernorm", C, c.rms_eps));
    LAMEM_RETURN_IF_ERROR(L.post_norm.Load(st, l + ".post_attention_layernorm", C, c.rms_eps));
    Mat w;
    LAMEM_RETURN_IF_ERROR(LoadStacked(
        st, {l + ".self_attn.q_proj.weight", l + ".self_attn.k_proj.weight", l + ".self_attn.v_proj.weight"}, C, C, &w));
    L.qkv.Set(std::move(w), Mat(), precision);
    LAMEM_RETURN_IF_ERROR(L.o.Load(st, l + ".self_attn.o_proj", C, C, false, precision));
    Mat gu;
    LAMEM_RETURN_IF_ERROR(LoadStacked(st, {l + ".mlp.gate_proj.weight", l + ".mlp.up_proj.weight"}, F, C, &gu));
    L.gate_up.Set(std::move(gu), Mat(), precision);
    LAMEM_RETURN_IF_ERROR(L.down.Load(st, l + ".mlp.down_proj", F, C, false, precision));
    L.memory_gate.clear();
    if (gated) {
      L.memory_gate.resize(c.heads);
      LAMEM_RETURN_IF_ERROR(st.ReadF32(l + ".self_attn.memory_gate", {c.heads}, L.memory_gate.data()));
      for (float& g : L.memory_gate) g = std::tanh(g);
    }
  }
  LAMEM_RETURN_IF_ERROR(norm_.Load(st, p + ".norm", C, c.rms_eps));
  rope_.Init(C / c.heads, c.rope_theta, max_positions);
  return Status::Ok();
}

Status Llama::Embed(const std::vector<int>& ids, Mat* out, int row0) const {
  if (out->cols() != cfg_.hidden || row0 < 0 || row0 + static_cast<int>(ids.size()) > out->rows())
    return nn::InvalidArgumentError("Embed: output rows/cols do not fit");
  for (size_t i = 0; i < ids.size(); ++i) {
    if (ids[i] < 0 || ids[i] >= cfg_.vocab)
      return nn::OutOfRangeError("token id " + std::to_string(ids[i]) + " outside the vocabulary of " +
                                 std::to_string(cfg_.vocab));
    std::memcpy(out->row(row0 + static_cast<int>(i)), embed_.row(ids[i]), sizeof(float) * cfg_.hidden);
  }
  return Status::Ok();
}

void Llama::SelfAttention(Layer& L, const Mat& x, Mat* qkv, Mat* attn) {
  const int T = x.rows(), C = cfg_.hidden, H = cfg_.heads;
  L.in_norm.Forward(x, &h_);
  L.qkv.Forward(h_, qkv);
  float* q = qkv->data();
  rope_.Apply(q, T, 3 * C, H, 0);
  rope_.Apply(q + C, T, 3 * C, H, 0);
  attn->Resize(T, C);
  nn::Attend(q, 3 * C, q + C, 3 * C, q + 2 * C, 3 * C, T, T, H, C / H, nn::AttnMask::Causal(), attn->data(), C,
             &scratch_);
}

void Llama::Residual(Layer& L, const Mat& attn, Mat* x) {
  L.o.Forward(attn, &proj_);
  for (size_t k = 0; k < x->size(); ++k) x->data()[k] += proj_.data()[k];
}

// x = x + down(silu(gate) * up).
void Llama::Mlp(Layer& L, Mat* x) {
  const int T = x->rows(), F = cfg_.ffn;
  L.post_norm.Forward(*x, &h_);
  L.gate_up.Forward(h_, &gu_);
  act_.Resize(T, F);
  for (int t = 0; t < T; ++t) {
    const float* g = gu_.row(t);
    const float* u = g + F;
    float* a = act_.row(t);
    for (int i = 0; i < F; ++i) a[i] = g[i] / (1.0f + nn::FastExp(-g[i])) * u[i];
  }
  L.down.Forward(act_, &proj_);
  for (size_t k = 0; k < x->size(); ++k) x->data()[k] += proj_.data()[k];
}

Status Llama::Forward(Mat* x, Mat* memory) {
  const int T = x->rows(), C = cfg_.hidden, H = cfg_.heads, dh = C / H;
  const int P = memory ? memory->rows() : 0;
  if (x->cols() != C) return nn::InvalidArgumentError("llm: input width " + std::to_string(x->cols()) + " != hidden");
  if (T <= 0 || T > rope_.max_pos())
    return nn::OutOfRangeError("llm: sequence of " + std::to_string(T) + " tokens exceeds " +
                               std::to_string(rope_.max_pos()));
  if (P > 0 && !gated_) return nn::InvalidArgumentError("llm: memory tokens given to a decoder without memory gates");
  if (P > 0 && (memory->cols() != C || P > rope_.max_pos()))
    return nn::InvalidArgumentError("llm: memory of [" + std::to_string(P) + " x " + std::to_string(memory->cols()) +
                                    "] does not fit a decoder of width " + std::to_string(C) + " and " +
                                    std::to_string(rope_.max_pos()) + " positions");
  for (Layer& L : layers_) {
    // x = x + o(attn(rope(q), rope(k), v)), causal.
    SelfAttention(L, *x, &qkv_, &attn_);
    if (P > 0) {
      // The memory's own rows (causal among themselves), then x's gated
      // attention over them: attn_x += tanh(g_h) attn(q_x, k_M, v_M).
      SelfAttention(L, *memory, &mqkv_, &mattn_);
      const float* q = qkv_.data();
      const float* mq = mqkv_.data();
      cross_.Resize(T, C);
      nn::Attend(q, 3 * C, mq + C, 3 * C, mq + 2 * C, 3 * C, T, P, H, dh, nn::AttnMask::None(), cross_.data(), C,
                 &scratch_);
      for (int t = 0; t < T; ++t)
        for (int h = 0; h < H; ++h) {
          const float g = L.memory_gate[h];
          float* a = attn_.row(t) + h * dh;
          const float* c = cross_.row(t) + h * dh;
          for (int i = 0; i < dh; ++i) a[i] += g * c[i];
        }
      Residual(L, mattn_, memory);
      Mlp(L, memory);
    }
    Residual(L, attn_, x);
    Mlp(L, x);
  }
  norm_.Forward(*x, x);
  return Status::Ok();
}

}  // namespace lamem::reasoner

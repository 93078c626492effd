// Scaled dot-product multi-head attention (softmax(QK^T/sqrt(d)) V) with an
// optional mask, rotary position embedding (RoPE, LLaMA/HF "rotate_half"
// convention) and the timm-style self-attention module (fused qkv Linear
// with optional bias, output proj).
//
// Heads run in parallel (OpenMP, one head per thread): with many small
// heads that beats sequential heads with a threaded GEMM (notes/cpu.md).
// Scratch lives in AttnScratch / the module: not thread-safe per instance.
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include "common/nn/linear.h"
#include "common/nn/mat.h"
#include "common/nn/status.h"

namespace lamem::nn {

// Which keys each query may attend to.
struct AttnMask {
  enum class Kind { kNone, kCausal, kDense };
  Kind kind = Kind::kNone;
  // kCausal: query i sits at key position q_offset + i and sees keys <= it.
  int q_offset = 0;
  // kDense: allowed[i * Tk + j] != 0 means query i may attend key j.
  // A query that may attend no key gets a zero output (not NaN).
  const uint8_t* allowed = nullptr;

  static AttnMask None() { return {}; }
  static AttnMask Causal(int q_offset = 0) { return {Kind::kCausal, q_offset, nullptr}; }
  static AttnMask Dense(const uint8_t* allowed) { return {Kind::kDense, 0, allowed}; }
};

// Precomputed RoPE cos/sin for positions [0, max_pos), head dim dh (even):
// inv_freq_i = theta^(-2i/dh); rotate pairs (i, i + dh/2).
class Rope {
 public:
  void Init(int head_dim, float theta, int max_pos);
  // Rotates `heads` heads of `T` rows (row stride ld floats) at positions
  // pos0.. pos0+T-1, in place. Positions must be < max_pos.
  void Apply(float* x, int T, int ld, int heads, int pos0) const;
  int head_dim() const { return dh_; }
  int max_pos() const { return max_pos_; }

 private:
  int dh_ = 0, max_pos_ = 0;
  std::vector<float> cos_, sin_;  // [max_pos x dh/2]
};

struct AttnScratch {
  Mat scores;  // [heads * Tq x Tk]
};

// out[Tq x heads*dh] = MHA(q, k, v); q/k/v/out are row-major with row
// strides ldq/ldk/ldv/ldo (so a fused qkv buffer can be passed directly).
void Attend(const float* q, int ldq, const float* k, int ldk, const float* v, int ldv, int Tq, int Tk,
            int heads, int head_dim, const AttnMask& mask, float* out, int ldo, AttnScratch* scratch);

// timm Attention: qkv = Linear(dim, 3*dim, bias), proj = Linear(dim, dim, bias=true).
// Keys <prefix>.qkv.{weight,bias}, <prefix>.proj.{weight,bias}.
class SelfAttention {
 public:
  Status Load(const weights::SafeTensors& st, const std::string& prefix, int dim, int heads, bool qkv_bias,
              GemmPrecision precision = GemmPrecision::kF32);
  // y[T x dim] = proj(MHA(x)); rope (may be null) rotates q and k at positions 0..T-1.
  void Forward(const Mat& x, const AttnMask& mask, const Rope* rope, Mat* y);
  int dim() const { return dim_; }
  int heads() const { return heads_; }

 private:
  int dim_ = 0, heads_ = 0;
  Linear qkv_, proj_;
  Mat qkv_out_, attn_out_;
  AttnScratch scratch_;
};

}  // namespace lamem::nn

#include "services/action_expert/dit.h"

#include <cmath>

#include "common/nn/activations.h"
#include "common/nn/safetensors.h"

namespace lamem::action_expert {

using nn::Mat;
using nn::Status;

namespace {
constexpr int kFreqDim = 256;  // DiT's frequency_embedding_size
}

Status DiT::Load(const weights::SafeTensors& st, const std::string& prefix, const ModelConfig& c,
                 nn::GemmPrecision precision) {
  const auto& a = c.action_expert;
  hidden_ = a.hidden;
  horizon_ = a.horizon;
  action_dim_ = a.action_dim;
  n_cond_ = c.llm.n_action_queries;
  const int H = hidden_, C = c.llm.hidden;
  LAMEM_RETURN_IF_ERROR(x_embed_.Load(st, prefix + ".x_embedder.linear", action_dim_, H, true, precision));
  LAMEM_RETURN_IF_ERROR(t_fc1_.Load(st, prefix + ".t_embedder.mlp.0", kFreqDim, H, true, precision));
  LAMEM_RETURN_IF_ERROR(t_fc2_.Load(st, prefix + ".t_embedder.mlp.2", H, H, true, precision));
  LAMEM_RETURN_IF_ERROR(z_embed_.Load(st, prefix + ".z_embedder.linear", C, H, true, precision));
  Mat uncond;
  LAMEM_RETURN_IF_ERROR(st.ReadMat(prefix + ".z_embedder.uncondition", {n_cond_, C}, &uncond));
  LAMEM_RETURN_IF_ERROR(st.ReadMat(prefix + ".positional_embedding", {n_cond_ + horizon_, H}, &pos_));
  nn::BlockOptions o;
  o.dim = H;
  o.heads = a.heads;
  o.mlp_hidden = 4 * H;
  o.qkv_bias = true;
  o.norm_affine = false;
  o.norm_eps = 1e-6f;
  o.act = nn::Activation::kGeluTanh;
  o.precision = precision;
  blocks_.clear();
  blocks_.resize(a.depth);
  for (int i = 0; i < a.depth; ++i)
    LAMEM_RETURN_IF_ERROR(blocks_[i].Load(st, prefix + ".blocks." + std::to_string(i), o));
  final_norm_.Set(H, Mat(), Mat(), false, 1e-6f);
  LAMEM_RETURN_IF_ERROR(final_.Load(st, prefix + ".final_layer.linear", H, action_dim_, true, precision));
  EmbedCondition(uncond, &null_cond_);
  // Sinusoid frequencies exp(-ln(10000) * i / half) in float, as the reference.
  freq_.Resize(1, kFreqDim / 2);
  for (int i = 0; i < kFreqDim / 2; ++i)
    freq_.data()[i] = std::exp(-std::log(10000.0f) * static_cast<float>(i) / static_cast<float>(kFreqDim / 2));
  return Status::Ok();
}

void DiT::EmbedCondition(const Mat& z_action, Mat* cond) { z_embed_.Forward(z_action, cond); }

void DiT::TimestepEmbedding(int t) {
  // [cos | sin](t * freq) -> Linear-SiLU-Linear.
  const int half = kFreqDim / 2;
  Mat& f = t_hidden_;
  f.Resize(1, kFreqDim);
  for (int i = 0; i < half; ++i) {
    const float arg = static_cast<float>(t) * freq_.data()[i];
    f.data()[i] = std::cos(arg);
    f.data()[half + i] = std::sin(arg);
  }
  t_fc1_.Forward(f, &out_);
  nn::Silu(&out_);
  t_fc2_.Forward(out_, &t_emb_);
}

void DiT::Assemble(const Mat& cond, int row0) {
  // [cond + t_emb ; x_embed(x)] + positional embedding (xe_ holds x_embed(x)).
  const int H = hidden_, T = n_cond_ + horizon_;
  for (int r = 0; r < T; ++r) {
    float* s = seq_.row(row0 + r);
    const float* p = pos_.row(r);
    if (r < n_cond_) {
      const float* c = cond.row(r);
      for (int i = 0; i < H; ++i) s[i] = (c[i] + t_emb_.data()[i]) + p[i];
    } else {
      const float* e = xe_.row(r - n_cond_);
      for (int i = 0; i < H; ++i) s[i] = e[i] + p[i];
    }
  }
}

void DiT::AssembleExtra(const Mat& extra) {
  const int H = hidden_;
  for (int r = 0; r < extra.rows(); ++r) {
    float* s = seq_.row(r);
    const float* e = extra.row(r);
    for (int i = 0; i < H; ++i) s[i] = e[i] + t_emb_.data()[i];
  }
}

void DiT::PredictNoise(const Mat& x, int t, const Mat& cond, Mat* eps, const Mat* extra) {
  const int E = extra ? extra->rows() : 0;
  TimestepEmbedding(t);
  x_embed_.Forward(x, &xe_);
  seq_.Resize(E + n_cond_ + horizon_, hidden_);
  if (E) AssembleExtra(*extra);
  Assemble(cond, E);
  for (auto& b : blocks_) b.Forward(&seq_, nn::AttnMask::None());
  final_norm_.Forward(seq_, &seq_);
  eps->Resize(horizon_, action_dim_);
  final_.Forward(seq_.row(E + n_cond_), horizon_, eps->data());
}

void DiT::PredictNoiseGuided(const Mat& x, int t, const Mat& cond, float scale, Mat* eps, const Mat* extra) {
  const int T = n_cond_ + horizon_, E = extra ? extra->rows() : 0, N = E + 2 * T;
  if (mask_extra_ != E) {
    // Rows [0, E + T): the conditional sequence; [E + T, N): the null one.
    pair_mask_.assign(static_cast<size_t>(N) * N, 0);
    for (int i = 0; i < N; ++i)
      for (int j = 0; j < N; ++j) pair_mask_[static_cast<size_t>(i) * N + j] = (i < E + T) == (j < E + T);
    mask_extra_ = E;
  }
  TimestepEmbedding(t);
  x_embed_.Forward(x, &xe_);
  seq_.Resize(N, hidden_);
  if (E) AssembleExtra(*extra);
  Assemble(cond, E);
  Assemble(null_cond_, E + T);
  const nn::AttnMask mask = nn::AttnMask::Dense(pair_mask_.data());
  for (auto& b : blocks_) b.Forward(&seq_, mask);
  final_norm_.Forward(seq_, &seq_);
  // Output rows: cond noise at [E + n_cond, E + T), null noise at [E + T + n_cond, N).
  eps2_.Resize(N, action_dim_);
  final_.Forward(seq_, &eps2_);
  eps->Resize(horizon_, action_dim_);
  for (int r = 0; r < horizon_; ++r)
    for (int k = 0; k < action_dim_; ++k) {
      const float c = eps2_.at(E + n_cond_ + r, k), u = eps2_.at(E + T + n_cond_ + r, k);
      eps->at(r, k) = u + scale * (c - u);
    }
}

}  // namespace lamem::action_expert

#include "services/memory/curator.h"

#include <cmath>

#include "services/memory/adaptive_pool.h"

namespace lamem::memory {

namespace {
int Root(int n) {
  int r = 0;
  while ((r + 1) * (r + 1) <= n) ++r;
  return r;
}
void Relu(nn::Mat* m) {
  float* p = m->data();
  for (size_t i = 0; i < m->size(); ++i) p[i] = p[i] > 0.0f ? p[i] : 0.0f;
}
}  // namespace

Status Curator::Load(const weights::SafeTensors& st, const MemoryDims& d, const std::string& prefix) {
  dim_ = d.hidden;
  grid_in_ = Root(d.n_image_tokens);
  grid_out_ = Root(d.m.n_short_tokens);
  residual_ = d.m.curator_residual;
  const int r = d.reduce_width(), s = d.se_hidden();
  LAMEM_RETURN_IF_ERROR(reduce_.Load(st, prefix + ".reduce", dim_, r, true));
  LAMEM_RETURN_IF_ERROR(se_fc1_.Load(st, prefix + ".se_fc1", r, s, true));
  LAMEM_RETURN_IF_ERROR(se_fc2_.Load(st, prefix + ".se_fc2", s, r, true));
  LAMEM_RETURN_IF_ERROR(expand_.Load(st, prefix + ".expand", r, dim_, true));
  return Status::Ok();
}

void Curator::Forward(const nn::Mat& x, nn::Mat* v) {
  const int n_s = grid_out_ * grid_out_;
  pooled_.Resize(n_s, dim_);
  AdaptiveAvgPoolGrid(x.data(), grid_in_, dim_, grid_out_, pooled_.data());
  reduce_.Forward(pooled_, &h_);
  Relu(&h_);
  // Squeeze: mean over the N_s tokens.
  const int r = h_.cols();
  squeeze_.Resize(1, r);
  for (int c = 0; c < r; ++c) {
    double s = 0;
    for (int t = 0; t < n_s; ++t) s += h_.at(t, c);
    squeeze_.at(0, c) = static_cast<float>(s / n_s);
  }
  se_fc1_.Forward(squeeze_, &z_);
  Relu(&z_);
  se_fc2_.Forward(z_, &gate_);
  // Excite: channel gate, then back to width C.
  float* g = gate_.data();
  for (int c = 0; c < r; ++c) g[c] = 1.0f / (1.0f + std::exp(-g[c]));
  for (int t = 0; t < n_s; ++t) {
    float* row = h_.row(t);
    for (int c = 0; c < r; ++c) row[c] *= g[c];
  }
  expand_.Forward(h_, v);
  if (residual_) {  // the skip path: v_s = P + SE(P)
    const float* p = pooled_.data();
    float* o = v->data();
    for (size_t i = 0; i < v->size(); ++i) o[i] += p[i];
  }
}

}  // namespace lamem::memory

#include "common/nn/transformer_block.h"

#include "common/nn/activations.h"
#include "common/nn/safetensors.h"

namespace lamem::nn {

Status TransformerBlock::Load(const weights::SafeTensors& st, const std::string& prefix,
                              const BlockOptions& opt) {
  opt_ = opt;
  LAMEM_RETURN_IF_ERROR(norm1_.Load(st, prefix + ".norm1", opt.dim, opt.norm_affine, opt.norm_eps));
  LAMEM_RETURN_IF_ERROR(attn_.Load(st, prefix + ".attn", opt.dim, opt.heads, opt.qkv_bias, opt.precision));
  LAMEM_RETURN_IF_ERROR(norm2_.Load(st, prefix + ".norm2", opt.dim, opt.norm_affine, opt.norm_eps));
  LAMEM_RETURN_IF_ERROR(fc1_.Load(st, prefix + ".mlp.fc1", opt.dim, opt.mlp_hidden, true, opt.precision));
  LAMEM_RETURN_IF_ERROR(fc2_.Load(st, prefix + ".mlp.fc2", opt.mlp_hidden, opt.dim, true, opt.precision));
  if (opt.layerscale) {
    LAMEM_RETURN_IF_ERROR(st.ReadMat(prefix + ".ls1.gamma", {opt.dim}, &ls1_));
    LAMEM_RETURN_IF_ERROR(st.ReadMat(prefix + ".ls2.gamma", {opt.dim}, &ls2_));
  }
  return Status::Ok();
}

void TransformerBlock::Forward(Mat* x, const AttnMask& mask, const Rope* rope) {
  const int T = x->rows(), D = opt_.dim;
  norm1_.Forward(*x, &h_);
  attn_.Forward(h_, mask, rope, &a_);
  for (int t = 0; t < T; ++t) {
    float* xr = x->row(t);
    const float* ar = a_.row(t);
    if (opt_.layerscale)
      for (int i = 0; i < D; ++i) xr[i] += ls1_.data()[i] * ar[i];
    else
      for (int i = 0; i < D; ++i) xr[i] += ar[i];
  }
  norm2_.Forward(*x, &h_);
  fc1_.Forward(h_, &m_);
  if (opt_.act == Activation::kGeluTanh)
    GeluTanh(&m_);
  else
    GeluErf(&m_);
  fc2_.Forward(m_, &a_);
  for (int t = 0; t < T; ++t) {
    float* xr = x->row(t);
    const float* ar = a_.row(t);
    if (opt_.layerscale)
      for (int i = 0; i < D; ++i) xr[i] += ls2_.data()[i] * ar[i];
    else
      for (int i = 0; i < D; ++i) xr[i] += ar[i];
  }
}

long long BlockParameterCount(const BlockOptions& o) {
  const long long d = o.dim, m = o.mlp_hidden;
  long long n = 0;
  if (o.norm_affine) n += 4 * d;                   // norm1, norm2
  n += 3 * d * d + (o.qkv_bias ? 3 * d : 0);       // qkv
  n += d * d + d;                                   // proj
  n += d * m + m + m * d + d;                       // fc1, fc2
  if (o.layerscale) n += 2 * d;
  return n;
}

}  // namespace lamem::nn

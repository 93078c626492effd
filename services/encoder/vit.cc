#include "services/encoder/vit.h"

#include "common/nn/safetensors.h"

namespace lamem::encoder {

using nn::Mat;
using nn::Status;

Status ViT::Load(const weights::SafeTensors& st, const std::string& p, const VisionConfig& v, int image_size,
                 nn::GemmPrecision precision) {
  cfg_ = v;
  size_ = image_size;
  grid_ = image_size / v.patch;
  const int W = v.width, P = v.patch, N = grid_ * grid_;
  // The conv weight [W,3,p,p] is a [W x 3pp] matrix in (c, ky, kx) order.
  Mat w;
  LAMEM_RETURN_IF_ERROR(st.ReadMat(p + ".patch_embed.proj.weight", {W, 3, P, P}, &w));
  Mat b;
  LAMEM_RETURN_IF_ERROR(st.ReadMat(p + ".patch_embed.proj.bias", {W}, &b));
  patch_.Set(std::move(w), std::move(b), precision);
  if (v.class_token) LAMEM_RETURN_IF_ERROR(st.ReadMat(p + ".cls_token", {1, 1, W}, &cls_));
  if (v.registers) {
    reg_.Resize(v.registers, W);
    LAMEM_RETURN_IF_ERROR(st.ReadF32(p + ".reg_token", {1, v.registers, W}, reg_.data()));
  }
  const int n_pos = N + (v.class_token ? 1 : 0);
  pos_.Resize(n_pos, W);
  LAMEM_RETURN_IF_ERROR(st.ReadF32(p + ".pos_embed", {1, n_pos, W}, pos_.data()));
  nn::BlockOptions o;
  o.dim = W;
  o.heads = v.heads;
  o.mlp_hidden = v.mlp;
  o.qkv_bias = true;
  o.norm_affine = true;
  o.norm_eps = 1e-6f;
  o.layerscale = v.layerscale;
  o.precision = precision;
  blocks_.clear();
  blocks_.resize(v.depth - 1);  // features come from the second-to-last block
  for (int i = 0; i < v.depth - 1; ++i)
    LAMEM_RETURN_IF_ERROR(blocks_[i].Load(st, p + ".blocks." + std::to_string(i), o));
  return Status::Ok();
}

void ViT::Forward(const uint8_t* rgb, Mat* features) {
  const int P = cfg_.patch, W = cfg_.width, N = grid_ * grid_, K = 3 * P * P;
  const int n_cls = cfg_.class_token ? 1 : 0, R = cfg_.registers;
  // im2col with per-backbone normalisation (x / 255 - mean) / std.
  cols_.Resize(N, K);
  float scale[3], shift[3];
  for (int c = 0; c < 3; ++c) {
    scale[c] = 1.0f / cfg_.std[c];
    shift[c] = cfg_.mean[c];
  }
  for (int gy = 0; gy < grid_; ++gy)
    for (int gx = 0; gx < grid_; ++gx) {
      float* col = cols_.row(gy * grid_ + gx);
      for (int c = 0; c < 3; ++c)
        for (int ky = 0; ky < P; ++ky)
          for (int kx = 0; kx < P; ++kx) {
            const int y = gy * P + ky, x = gx * P + kx;
            const float v = static_cast<float>(rgb[(static_cast<size_t>(y) * size_ + x) * 3 + c]) / 255.0f;
            col[(c * P + ky) * P + kx] = (v - shift[c]) * scale[c];
          }
    }
  patch_.Forward(cols_, &pe_);
  // Tokens: [cls; registers; patches]; pos_embed covers cls + patches.
  tokens_.Resize(n_cls + R + N, W);
  if (n_cls)
    for (int k = 0; k < W; ++k) tokens_.at(0, k) = cls_.data()[k] + pos_.at(0, k);
  for (int r = 0; r < R; ++r)
    for (int k = 0; k < W; ++k) tokens_.at(n_cls + r, k) = reg_.at(r, k);
  for (int i = 0; i < N; ++i)
    for (int k = 0; k < W; ++k) tokens_.at(n_cls + R + i, k) = pe_.at(i, k) + pos_.at(n_cls + i, k);
  for (auto& b : blocks_) b.Forward(&tokens_, nn::AttnMask::None());
  features->Resize(N, W);
  features->CopyRowsFrom(tokens_, n_cls + R, N, 0);
}

}  // namespace lamem::encoder

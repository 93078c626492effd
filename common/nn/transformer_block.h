// lamem::nn::TransformerBlock: the pre-LN ViT/DiT block (timm naming)
//   x = x + ls1 * Attn(LN1(x));  x = x + ls2 * MLP(LN2(x)),  MLP = fc2(act(fc1))
// Keys under <prefix>: norm1.*, attn.qkv.*, attn.proj.*, norm2.*, mlp.fc1.*,
// mlp.fc2.*, and ls1.gamma / ls2.gamma with LayerScale (DINOv2).
// Used by the ViT backbones, the DiT action expert and the memory formers.
// Not thread-safe (owns scratch buffers).
#pragma once

#include <string>

#include "common/nn/attention.h"
#include "common/nn/linear.h"
#include "common/nn/norm.h"

namespace lamem::nn {

enum class Activation { kGeluErf, kGeluTanh };

struct BlockOptions {
  int dim = 0;
  int heads = 0;
  int mlp_hidden = 0;
  bool qkv_bias = true;
  bool norm_affine = true;  // DiT blocks use LayerNorm without affine
  float norm_eps = 1e-6f;
  Activation act = Activation::kGeluErf;
  bool layerscale = false;
  GemmPrecision precision = GemmPrecision::kF32;
};

class TransformerBlock {
 public:
  Status Load(const weights::SafeTensors& st, const std::string& prefix, const BlockOptions& opt);
  // In place on x [T x dim].
  void Forward(Mat* x, const AttnMask& mask, const Rope* rope = nullptr);
  const BlockOptions& options() const { return opt_; }

 private:
  BlockOptions opt_;
  LayerNorm norm1_, norm2_;
  SelfAttention attn_;
  Linear fc1_, fc2_;
  Mat ls1_, ls2_;
  Mat h_, a_, m_;
};

// Parameter count of one block with these options (for ParameterCount).
long long BlockParameterCount(const BlockOptions& opt);

}  // namespace lamem::nn

// lamem::encoder::ViT: one DINOv2/SigLIP-style vision backbone.
// patch_embed (Conv2d(3, W, p, stride p) run as a GEMM over patches in
// (channel, ky, kx) order) -> [cls] + pos_embed -> [registers] (no position
// embedding, after cls, as DINOv2-reg) -> blocks -> features of the
// SECOND-TO-LAST block (Prismatic), class/register tokens dropped.
// The last block is never run and not loaded.
// Keys under "vision.<i>.": patch_embed.proj.{weight [W,3,p,p], bias},
// cls_token [1,1,W], reg_token [1,R,W], pos_embed [1, N(+1), W], blocks.N.*.
// Not thread-safe (owns scratch).
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include "common/model/config.h"
#include "common/nn/linear.h"
#include "common/nn/transformer_block.h"

namespace lamem::encoder {

class ViT {
 public:
  nn::Status Load(const weights::SafeTensors& st, const std::string& prefix, const VisionConfig& v, int image_size,
                  nn::GemmPrecision precision = nn::GemmPrecision::kF32);
  // rgb: image_size x image_size x 3 uint8 (already resized) -> features [N_i x W].
  void Forward(const uint8_t* rgb, nn::Mat* features);
  int width() const { return cfg_.width; }

 private:
  VisionConfig cfg_;
  int size_ = 0, grid_ = 0;
  nn::Linear patch_;
  nn::Mat cls_, reg_, pos_;
  std::vector<nn::TransformerBlock> blocks_;
  nn::Mat cols_, tokens_, pe_;
};

}  // namespace lamem::encoder

// SlotTailBlock: the last pre-LN block of the query builder B and of the
// memory formers, computed for the slot rows only.
//
// After the last block only the slot rows are read (eq. 6: [-K_q:], eq. 8:
// [-L:]), and slot rows attend to every row without a mask. So the last
// block needs LN1 + qkv for all T rows (keys and values) but attention,
// proj and the MLP only for the slots: for the paper's sizes (~290 rows in
// B, ~144 in F_v, 8 slots) this removes about a third of the memory path's
// FLOPs. Same weights and math as lamem::nn::TransformerBlock
// (<prefix>.norm1, attn.qkv, attn.proj, norm2, mlp.fc1, mlp.fc2).
// Not thread-safe: owns scratch buffers.
#pragma once

#include <string>
#include <vector>

#include "common/nn/attention.h"
#include "common/nn/linear.h"
#include "common/nn/mat.h"
#include "common/nn/norm.h"
#include "common/nn/transformer_block.h"
#include "common/status.h"
#include "common/nn/safetensors.h"

namespace lamem::memory {

struct MemoryDims;

class SlotTailBlock {
 public:
  Status Load(const weights::SafeTensors& st, const std::string& prefix, const nn::BlockOptions& opt);
  // Rows [first, T) of x become the block's output for them (attending to
  // all T rows); rows [0, first) are left as they were (not computed).
  void Forward(nn::Mat* x, int first);

 private:
  int dim_ = 0, heads_ = 0;
  nn::LayerNorm norm1_, norm2_;
  nn::Linear qkv_, proj_, fc1_, fc2_;
  nn::Mat h_, qkv_out_, attn_, a_, m_;
  nn::AttnScratch scratch_;
};

// Loads <prefix>.blocks.0 .. blocks.<n-1> (n = d.m.blocks): the first n-1
// as full blocks into `full`, the last into `tail` (*has_tail = n >= 1).
Status LoadBlocks(const weights::SafeTensors& st, const MemoryDims& d, const std::string& prefix,
                  std::vector<nn::TransformerBlock>* full, SlotTailBlock* tail, bool* has_tail);

}  // namespace lamem::memory

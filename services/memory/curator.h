// Curator: the learnable short-term compression C_s of eq. 3 (§3.3).
//
//   P   = AdaptiveAvgPool(X_t)            sqrt(N_i)^2 grid -> sqrt(N_s)^2 tokens
//   h   = ReLU(P W_r + b_r)               [N_s x C/4]   curator.reduce
//   e   = sigmoid(W_2 ReLU(W_1 mean(h)))  [C/4]         curator.se_fc1 (C/4 -> C/16), se_fc2
//   v_s = (h * e) W_x + b_x               [N_s x C]     curator.expand
//   v_s = P + (h * e) W_x + b_x           with memory.curator_residual (an SE-ResNet
//                                         block: training starts it with W_x = 0, b_x = 0,
//                                         so the unit is first the pooled X_t itself)
//
// The squeeze-and-excitation gate e is channel-wise and shared by all N_s
// tokens (Hu et al.). Every Linear has a bias. The key k_s = mean(v_s) is
// taken by the Vault (AppendMeanKey). The long-term unit is H_action as is
// and needs no curator parameters.
// Not thread-safe: owns scratch buffers (no allocation after the first call).
#pragma once

#include "common/nn/linear.h"
#include "common/nn/mat.h"
#include "common/status.h"
#include "common/nn/safetensors.h"
#include "services/memory/memory_dims.h"

namespace lamem::memory {

class Curator {
 public:
  // Reads <prefix>.reduce/.se_fc1/.se_fc2/.expand (.weight, .bias).
  Status Load(const weights::SafeTensors& st, const MemoryDims& d, const std::string& prefix = "curator");
  // x [N_i x C] (validated by the caller) -> v [N_s x C].
  void Forward(const nn::Mat& x, nn::Mat* v);

 private:
  int grid_in_ = 0, grid_out_ = 0, dim_ = 0;
  bool residual_ = false;
  nn::Linear reduce_, se_fc1_, se_fc2_, expand_;
  nn::Mat pooled_, h_, squeeze_, z_, gate_;
};

}  // namespace lamem::memory

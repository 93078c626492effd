// MemoryDims: every size the memory modules need, taken from a ModelConfig
// (its `memory` section plus llm.hidden = C, the patch count N_i,
// llm.n_action_queries = N_a and llm.max_instruction_tokens), and validated
// once so the modules themselves can trust them.
// Also the exact parameter count of the layout in docs/MODEL.md ("## Memory").
// Plain value: thread-compatible.
#pragma once

#include "common/model/config.h"
#include "common/nn/transformer_block.h"
#include "common/status.h"

namespace lamem::memory {

struct MemoryDims {
  int hidden = 0;                  // C
  int n_image_tokens = 0;          // N_i, a perfect square (the patch grid)
  int n_action_tokens = 0;         // N_a: rows of a long-term unit
  int max_instruction_tokens = 0;  // bound on I's rows (0 = no bound)
  MemoryConfig m;                  // N_s, L, K, K_q, L_s, L_l, heads, mlp_ratio, blocks, use_*
  // eps of every LayerNorm in the memory modules (block norms included);
  // fixed, not in the config, and the same in training/lamem_ref/memory.py.
  float ln_eps = 1e-6f;

  static Status FromConfig(const ModelConfig& c, MemoryDims* out);
  Status Validate() const;

  int reduce_width() const { return hidden / 4; }         // SE bottleneck width C/4
  int se_hidden() const { return hidden / 16 > 0 ? hidden / 16 : 1; }  // squeeze width
  int mlp_hidden() const { return static_cast<int>(hidden * m.mlp_ratio); }
  bool any() const { return m.use_short || m.use_long; }
};

// Options of every block in the seeker and the condensers: pre-LN, qkv with
// bias, affine LayerNorms (eps ln_eps), exact GELU, no LayerScale.
nn::BlockOptions MemoryBlockOptions(const MemoryDims& d);

// Number of parameters under curator.*, seeker.*, condenser.short.* and
// condenser.long.* (a vault switched off has none, and neither has a
// consumption that does not condense). Equals the numel of the PyTorch
// reference's state_dict (checked by the parity test).
long long MemoryParameterCount(const MemoryDims& d);

}  // namespace lamem::memory

// Condenser: one latent memory former of eq. 8 (§3.4), F_v (prefix
// "condenser.short", L_s slots) or F_c ("condenser.long", L_l slots).
//
//   S = F([Q_t; Z; T]) under the slot mask (slot rows T attend to all rows,
//       Q_t and Z rows do not see the slots);
//   M = Linear(LN(S[-L:]))              [L x C], into the LLM embedding space
//
// F is `blocks` pre-LN transformer blocks (<prefix>.blocks.<i>.*), then
// <prefix>.norm.* and <prefix>.proj.* (Linear(C, C) with bias); T is
// <prefix>.slots [L x C]. Z holds the retrieved units' values, in temporal
// order; an empty vault gives Z with 0 rows, i.e. F([Q_t; T]).
// Not thread-safe: owns scratch buffers (no allocation in steady state).
#pragma once

#include <string>
#include <vector>

#include "common/nn/linear.h"
#include "common/nn/mat.h"
#include "common/nn/norm.h"
#include "common/nn/transformer_block.h"
#include "common/status.h"
#include "common/nn/safetensors.h"
#include "services/memory/memory_dims.h"
#include "services/memory/slot_tail_block.h"

namespace lamem::memory {

class Condenser {
 public:
  Status Load(const weights::SafeTensors& st, const MemoryDims& d, int n_slots, const std::string& prefix);
  // Z given as `n_units` pointers to blocks of `rows_per_unit` rows of C
  // floats (the vault's values, copied straight into the sequence).
  void Forward(const nn::Mat& q_t, const float* const* units, int n_units, int rows_per_unit, nn::Mat* out);
  // Z as one matrix [N_z x C] (N_z may be 0).
  void Forward(const nn::Mat& q_t, const nn::Mat& z, nn::Mat* out);

  int n_slots() const { return slots_; }
  // [Q_t; Z; T] of the last Forward before the final LayerNorm: slot rows
  // after all blocks, the other rows after all but the last block (the last
  // runs for the slots only, slot_tail_block.h). Introspection, tests.
  const nn::Mat& sequence() const { return seq_; }
  nn::Mat* mutable_slots() { return &slot_init_; }

 private:
  void Run(int n_ctx, nn::Mat* out);

  int dim_ = 0, slots_ = 0;
  std::vector<nn::TransformerBlock> blocks_;  // all but the last
  SlotTailBlock tail_;                        // the last (when blocks >= 1)
  bool has_tail_ = false;
  nn::LayerNorm norm_;
  nn::Linear proj_;
  nn::Mat slot_init_, seq_, normed_;
  std::vector<uint8_t> mask_;
};

}  // namespace lamem::memory

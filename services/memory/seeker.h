// Seeker: the latent memory seeker of §3.4 — query builder B (eq. 6) and
// cosine top-K retrieval (eq. 7).
//
//   Q_con = [X_t; I];  S = B([Q_con; Q_init]) under the slot mask
//   (slot rows attend to everything, Q_con rows only to Q_con);
//   Q_t = LN(S[-K_q:]);  q_t = mean(Q_t)
//
// B is `blocks` pre-LN transformer blocks (seeker.blocks.<i>.*), then the
// final LayerNorm seeker.norm.*; Q_init is seeker.query_init [K_q x C].
// Retrieval ranks a vault's units by cosine(q_t, key) (vault.h's Cosine),
// ties -> the lower (earlier) index, keeps the top K (all of them when the
// vault holds fewer) and returns them in temporal order with their scores.
// Not thread-safe: owns scratch buffers (no allocation in steady state).
#pragma once

#include <string>
#include <utility>
#include <vector>

#include "common/nn/mat.h"
#include "common/nn/norm.h"
#include "common/nn/transformer_block.h"
#include "common/status.h"
#include "common/nn/safetensors.h"
#include "services/memory/memory_dims.h"
#include "services/memory/slot_tail_block.h"
#include "services/memory/vault.h"

namespace lamem::memory {

class Seeker {
 public:
  Status Load(const weights::SafeTensors& st, const MemoryDims& d, const std::string& prefix = "seeker");
  // Q_t [K_q x C] from X_t [N_x x C] and I [N_I x C] (N_I may be 0); inputs
  // validated by the caller. Also computes q_t (query_vector()).
  void BuildQuery(const nn::Mat& x, const nn::Mat& instr, nn::Mat* q_t);
  // q_t = mean(Q_t) of the last BuildQuery, [C] (rows mean in double).
  const float* query_vector() const { return q_vec_.data(); }
  // [Q_con; Q_init] of the last BuildQuery, before the final LayerNorm: the
  // slot rows after all blocks, the Q_con rows after all but the last block
  // (the last block runs for the slots only, slot_tail_block.h).
  // Introspection and the masking tests.
  const nn::Mat& sequence() const { return seq_; }
  nn::Mat* mutable_query_init() { return &query_init_; }

 private:
  int dim_ = 0, slots_ = 0;
  std::vector<nn::TransformerBlock> blocks_;  // all but the last
  SlotTailBlock tail_;                        // the last (when blocks >= 1)
  bool has_tail_ = false;
  nn::LayerNorm norm_;
  nn::Mat query_init_, seq_;
  std::vector<float> q_vec_;
  std::vector<uint8_t> mask_;
};

// One vault's retrieval result (eq. 7), in temporal order.
struct Retrieval {
  std::vector<int> index;      // positions in the vault, increasing
  std::vector<double> score;   // cosine(q_t, key) of each
  // Scratch for ranking (kept to avoid reallocation).
  std::vector<std::pair<double, int>> ranked;
};

// Top-K of `vault` by cosine(q, key) (q has vault.dim() floats).
void RetrieveTopK(const float* q, const Vault& vault, int k, Retrieval* out);

}  // namespace lamem::memory

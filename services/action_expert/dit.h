// lamem::action_expert::DiT: the diffusion action expert eps_theta(a_n, n, Z_action)
// (paper eq. 10), laid out as CogACT's DiT with the condition given as
// in-sequence tokens:
//   S = [z_embedder.linear(Z_action) + t_emb ; x_embedder.linear(a_n)] + positional_embedding
//   S = blocks(S)   (pre-LN, LayerNorm without affine, eps 1e-6, qkv bias, GELU-tanh MLP x4)
//   eps = final_layer.linear(LN(S))[-horizon:]
// t_emb = t_embedder.mlp(sinusoidal_256(t)) (Linear-SiLU-Linear).
// Keys under "action_expert.": x_embedder.linear, t_embedder.mlp.0 / .2,
// z_embedder.linear, z_embedder.uncondition [N_a, C] (the learned null
// condition for classifier-free guidance), positional_embedding
// [N_a + horizon, H], blocks.N.*, final_layer.linear.
// Extra conditioning tokens (Table-4 ablations, MemoryConsumption::PolicyRows;
// training/lamem_ref/ablations.py dit_forward): E rows [E x H] from
// PolicyMemory, each + t_emb, placed BEFORE the Z_action tokens:
//   S = [extra + t_emb ; (z_embedder.linear(Z_action) + t_emb ; x_embedder.linear(a_n)) + positional_embedding]
// (the positional embedding covers only [Z_action; a_n]). With no extra rows
// this is exactly the plain DiT. The null condition of classifier-free
// guidance never has extra tokens (lamem_train/sampling.py).
// Not thread-safe (owns scratch buffers).
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include "common/model/config.h"
#include "common/nn/linear.h"
#include "common/nn/norm.h"
#include "common/nn/transformer_block.h"

namespace lamem::action_expert {

class DiT {
 public:
  nn::Status Load(const weights::SafeTensors& st, const std::string& prefix, const ModelConfig& c,
                  nn::GemmPrecision precision = nn::GemmPrecision::kF32);

  // z_embedder.linear(z): computed once per request, reused by every step.
  void EmbedCondition(const nn::Mat& z_action, nn::Mat* cond);
  // The embedded null condition (CFG), computed at Load.
  const nn::Mat& null_condition() const { return null_cond_; }
  // eps [horizon x action_dim] for noisy actions x at timestep t; `extra`
  // (null or [E x hidden], E may be 0) are extra conditioning tokens.
  void PredictNoise(const nn::Mat& x, int t, const nn::Mat& cond, nn::Mat* eps, const nn::Mat* extra = nullptr);
  // Classifier-free guidance in one batched pass: the conditional sequence
  // (E + N_a + H rows) and the null-condition one (N_a + H rows, no extra
  // tokens) are stacked, a block-diagonal attention mask keeps them apart;
  // eps = eps_null + scale (eps_cond - eps_null).
  void PredictNoiseGuided(const nn::Mat& x, int t, const nn::Mat& cond, float scale, nn::Mat* eps,
                          const nn::Mat* extra = nullptr);

  int horizon() const { return horizon_; }
  int action_dim() const { return action_dim_; }
  int n_cond() const { return n_cond_; }

 private:
  int hidden_ = 0, horizon_ = 0, action_dim_ = 0, n_cond_ = 0;
  nn::Linear x_embed_, t_fc1_, t_fc2_, z_embed_, final_;
  std::vector<nn::TransformerBlock> blocks_;
  nn::LayerNorm final_norm_;
  nn::Mat pos_, null_cond_;
  // Fills rows [row0, row0 + n_cond + horizon) of seq_ for one sequence.
  void Assemble(const nn::Mat& cond, int row0);
  // Fills rows [0, E) of seq_ with extra + t_emb.
  void AssembleExtra(const nn::Mat& extra);
  void TimestepEmbedding(int t);

  // Block-diagonal [(E + 2T) x (E + 2T)] mask for the guided pass, built for
  // mask_extra_ = E extra rows (rebuilt when E changes).
  std::vector<uint8_t> pair_mask_;
  int mask_extra_ = -1;
  nn::Mat freq_, t_hidden_, t_emb_, seq_, xe_, out_, eps2_;
};

}  // namespace lamem::action_expert

// lamem::reasoner::Weaver: the latent memory weaver + reasoner (paper eq. 9,
// extended by the robot's state token s_t, docs/MODEL.md "State token")
//   S_t = [BOS; M_short + 1 b_s^T; M_long + 1 b_l^T; X_t; s_t; I; Q_action]
//   Z_action = final-norm hidden states of the last N_a positions.
// The prompt embeddings I come with BOS in row 0 (tokenizer order); BOS is
// placed first and the memory tokens right after it; s_t (the encoder's
// state projector, [1 x C]) sits right after X_t, before the rest of the
// prompt, and only when the config declares a state (null otherwise). A
// vault switched off (null pointer) leaves its tokens out; tokens for a vault
// the config switches off (memory.use_short/use_long false) are an error, and
// so is a state token the config does not declare or a missing one it does.
// With memory.gate "tanh" the same memory rows (with b_s / b_l) go to the
// decoder's gated memory attention instead of into S_t (llama.h).
// Which memory rows are woven, and how many, is the checkpoint's
// MemoryConsumption's answer (common/model/memory_consumption.h: WovenRows).
// Keys: weaver.b_s, weaver.b_l, weaver.action_queries [N_a x C], plus the
// llm.* decoder.
// Not thread-safe (owns scratch); one instance per serving thread.
#pragma once

#include <memory>

#include "common/model/config.h"
#include "common/model/memory_consumption.h"
#include "services/reasoner/llama.h"

namespace lamem::reasoner {

class Weaver {
 public:
  nn::Status Load(const weights::SafeTensors& st, const ModelConfig& c,
                  nn::GemmPrecision precision = nn::GemmPrecision::kF32);
  // prompt [n x C] (BOS first), x_t [N_i x C], state s_t [1 x C] or null
  // (null iff the config declares no state), m_short [L_s x C] or null,
  // m_long [L_l x C] or null -> z_action [N_a x C]. Rows as the memory
  // consumption weaves them (WovenRows): for weaver_raw the retrieved units
  // Z_v [k N_s x C] / Z_c [k N_a x C], 0 <= k <= K.
  nn::Status Forward(const nn::Mat& prompt, const nn::Mat& x_t, const nn::Mat* state, const nn::Mat* m_short,
                     const nn::Mat* m_long, nn::Mat* z_action);
  // One step as the checkpoint's memory consumption reads it: `state` is s_t
  // ([0 x C] without a declared state); m_short / m_long are the memory
  // stage's output (MemoryReadout), woven only where the memory consumption
  // weaves that vault (WeavesVault, eq. 9), left out otherwise (the Table-4
  // ablations give them to the action expert instead). The reasoner service and the
  // model library both call this.
  nn::Status ForwardStep(const nn::Mat& prompt, const nn::Mat& x_t, const nn::Mat& state, const nn::Mat& m_short,
                         const nn::Mat& m_long, nn::Mat* z_action);
  Llama& llm() { return llm_; }
  // The assembled S_t of the last Forward (before the decoder), for tests.
  const nn::Mat& last_sequence_input() const { return s_in_; }

 private:
  ModelConfig cfg_;
  std::shared_ptr<const MemoryConsumption> memory_;  // from cfg_, at Load
  Llama llm_;
  nn::Mat b_s_, b_l_, queries_, s_, s_in_, mem_;
};

}  // namespace lamem::reasoner

#include "services/reasoner/weaver.h"

#include <cmath>

#include "common/nn/safetensors.h"

namespace lamem::reasoner {

using nn::Mat;
using nn::Status;

Status Weaver::Load(const weights::SafeTensors& st, const ModelConfig& c, nn::GemmPrecision precision) {
  cfg_ = c;
  memory_ = MemoryConsumption::Create(c);
  const int C = c.llm.hidden;
  LAMEM_RETURN_IF_ERROR(st.ReadMat("weaver.b_s", {C}, &b_s_));
  LAMEM_RETURN_IF_ERROR(st.ReadMat("weaver.b_l", {C}, &b_l_));
  LAMEM_RETURN_IF_ERROR(st.ReadMat("weaver.action_queries", {c.llm.n_action_queries, C}, &queries_));
  const int max_pos = c.SequenceLength(c.llm.max_instruction_tokens);
  return llm_.Load(st, "llm", c.llm, max_pos, precision, c.memory.gated);
}

namespace {
ConditioningRows Exactly(int n) { return {n, n, 1}; }

Status CheckInput(const char* what, const Mat& m, ConditioningRows rows, int cols) {
  if (!rows.Accepts(m.rows()) || m.cols() != cols) {
    const std::string expected = rows.min == rows.max ? std::to_string(rows.max)
                                                      : "a multiple of " + std::to_string(rows.unit) + " up to " +
                                                            std::to_string(rows.max);
    return nn::InvalidArgumentError(std::string("weaver: ") + what + " is [" + std::to_string(m.rows()) + " x " +
                                    std::to_string(m.cols()) + "], expected [" + expected + " x " +
                                    std::to_string(cols) + "]");
  }
  for (size_t i = 0; i < m.size(); ++i)
    if (!std::isfinite(m.data()[i]))
      return Status(ErrorCode::kNonFinite, std::string("weaver: ") + what + " holds a non-finite value");
  return Status::Ok();
}
}  // namespace

Status Weaver::Forward(const Mat& prompt, const Mat& x_t, const Mat* state, const Mat* m_short, const Mat* m_long,
                       Mat* z) {
  const int C = cfg_.llm.hidden, Na = cfg_.llm.n_action_queries;
  if (prompt.rows() < 1 || prompt.rows() > cfg_.llm.max_instruction_tokens)
    return nn::OutOfRangeError("weaver: prompt has " + std::to_string(prompt.rows()) + " tokens, allowed 1.." +
                               std::to_string(cfg_.llm.max_instruction_tokens));
  LAMEM_RETURN_IF_ERROR(CheckInput("prompt", prompt, Exactly(prompt.rows()), C));
  LAMEM_RETURN_IF_ERROR(CheckInput("X_t", x_t, Exactly(cfg_.NumPatches()), C));
  if ((state != nullptr) != (cfg_.NumStateTokens() == 1))
    return nn::InvalidArgumentError(state ? "weaver: a state token given, but the config declares no state"
                                          : "weaver: no state token, but the config declares a state of " +
                                                std::to_string(cfg_.StateDim()) + " values");
  if (state) LAMEM_RETURN_IF_ERROR(CheckInput("s_t", *state, Exactly(1), C));
  if ((m_short && !cfg_.memory.use_short) || (m_long && !cfg_.memory.use_long))
    return nn::InvalidArgumentError("weaver: memory tokens given for a vault the config switches off");
  if ((m_short || m_long) && !memory_->Weaves())
    return nn::InvalidArgumentError(std::string("weaver: memory tokens given, but memory.consumer ") +
                                    memory_->name() + " hands them to the action expert");
  if (m_short) LAMEM_RETURN_IF_ERROR(CheckInput("M_short", *m_short, memory_->WovenRows(false), C));
  if (m_long) LAMEM_RETURN_IF_ERROR(CheckInput("M_long", *m_long, memory_->WovenRows(true), C));
  const int ns = m_short ? m_short->rows() : 0, nl = m_long ? m_long->rows() : 0;
  const int nst = state ? 1 : 0;
  // Gated (memory.gate tanh): the memory rows go to the decoder beside S_t, not into it.
  const bool gated = cfg_.memory.gated;
  const int T = prompt.rows() + (gated ? 0 : ns + nl) + x_t.rows() + nst + Na;
  s_.Resize(T, C);
  mem_.Resize(gated ? ns + nl : 0, C);
  Mat& m = gated ? mem_ : s_;
  int r = 0;
  s_.CopyRowsFrom(prompt, 0, 1, r++);  // BOS
  int mr = gated ? 0 : r;
  for (int i = 0; i < ns; ++i, ++mr)
    for (int k = 0; k < C; ++k) m.at(mr, k) = m_short->at(i, k) + b_s_.data()[k];
  for (int i = 0; i < nl; ++i, ++mr)
    for (int k = 0; k < C; ++k) m.at(mr, k) = m_long->at(i, k) + b_l_.data()[k];
  if (!gated) r = mr;
  s_.CopyRowsFrom(x_t, 0, x_t.rows(), r);
  r += x_t.rows();
  if (state) s_.CopyRowsFrom(*state, 0, 1, r++);  // s_t right after X_t
  s_.CopyRowsFrom(prompt, 1, prompt.rows() - 1, r);
  r += prompt.rows() - 1;
  s_.CopyRowsFrom(queries_, 0, Na, r);
  s_in_ = s_;
  LAMEM_RETURN_IF_ERROR(llm_.Forward(&s_, gated && mem_.rows() > 0 ? &mem_ : nullptr));
  z->Resize(Na, C);
  z->CopyRowsFrom(s_, T - Na, Na, 0);
  return Status::Ok();
}

Status Weaver::ForwardStep(const Mat& prompt, const Mat& x_t, const Mat& state, const Mat& m_short,
                           const Mat& m_long, Mat* z_action) {
  return Forward(prompt, x_t, cfg_.NumStateTokens() == 1 ? &state : nullptr,
                 memory_->WeavesVault(false) ? &m_short : nullptr, memory_->WeavesVault(true) ? &m_long : nullptr,
                 z_action);
}

}  // namespace lamem::reasoner

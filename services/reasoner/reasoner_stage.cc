#include "services/reasoner/reasoner_stage.h"

#include "common/model/memory_conditioning.h"
#include "common/service/tensor_mat.h"
#include "common/validate.h"

namespace lamem::reasoner {

Status ReasonerStage::Create(const weights::Checkpoint& ckpt, std::chrono::milliseconds join_timeout, Emit emit,
                             Fail fail, std::unique_ptr<ReasonerStage>* out) {
  auto s = std::unique_ptr<ReasonerStage>(new ReasonerStage());
  s->config_ = ckpt.config;
  s->memory_ = MemoryConsumption::Create(ckpt.config);
  s->uses_memory_ = ckpt.config.memory.use_short || ckpt.config.memory.use_long;
  s->join_timeout_ = join_timeout;
  s->emit_ = std::move(emit);
  s->fail_ = std::move(fail);
  LAMEM_RETURN_IF_ERROR(s->weaver_.Load(*ckpt.weights, ckpt.config));
  *out = std::move(s);
  return Status::Ok();
}

Status ReasonerStage::ValidateEncoded(const msg::EncodedObservation& e) const {
  LAMEM_RETURN_IF_ERROR(ValidateEpisodeStep(e.episode_id, e.step));
  TensorSpec x;
  x.dims = {config_.NumPatches(), config_.llm.hidden};
  LAMEM_RETURN_IF_ERROR(ValidateTensor(e.visual_tokens, x, "visual_tokens"));
  TensorSpec i;
  i.dims = {TensorSpec::kAnyDim, config_.llm.hidden};
  i.max_dim = static_cast<uint32_t>(config_.llm.max_instruction_tokens + 1);
  LAMEM_RETURN_IF_ERROR(ValidateTensor(e.instruction_tokens, i, "instruction_tokens"));
  if (e.instruction_tokens.shape[0] == 0) return {ErrorCode::kInvalidArgument, "instruction_tokens: no tokens (BOS missing)"};
  // s_t: one row when the checkpoint declares a state, none otherwise.
  TensorSpec st;
  st.dims = {config_.NumStateTokens(), config_.llm.hidden};
  if (Status s = ValidateTensor(e.state_tokens, st, "state_tokens"); !s.ok()) {
    return {s.code(), s.message() + " (the checkpoint " +
                          (config_.StateDim() > 0 ? "declares a state of " + std::to_string(config_.StateDim()) +
                                                        " values: one state token"
                                                  : std::string("declares no state: no state token")) +
                          ")"};
  }
  return Status::Ok();
}

Status ReasonerStage::ValidateMemory(const msg::MemoryTokens& m) const {
  LAMEM_RETURN_IF_ERROR(ValidateEpisodeStep(m.episode_id, m.step));
  LAMEM_RETURN_IF_ERROR(ValidateMemoryTokens(*memory_, config_.llm.hidden, m.memory_short, false, "memory_short"));
  return ValidateMemoryTokens(*memory_, config_.llm.hidden, m.memory_long, true, "memory_long");
}

void ReasonerStage::OnEncoded(msg::EncodedObservation&& e, Clock::time_point now) {
  if (Status s = ValidateEncoded(e); !s.ok()) return fail_(e.episode_id, e.step, s);
  const Key key{e.episode_id, e.step};
  if (auto cached = replies_.Find(key.first, key.second)) return emit_(*cached);
  auto& p = pending_[key];
  if (!p.encoded && !p.memory) p.deadline = now + join_timeout_;
  p.encoded = std::move(e);
  TryRun(key);
}

void ReasonerStage::OnMemory(msg::MemoryTokens&& m, Clock::time_point now) {
  if (!uses_memory_) return;
  if (Status s = ValidateMemory(m); !s.ok()) return fail_(m.episode_id, m.step, s);
  const Key key{m.episode_id, m.step};
  if (replies_.Find(key.first, key.second)) return;  // already answered (the encoded retry re-emits)
  auto& p = pending_[key];
  if (!p.encoded && !p.memory) p.deadline = now + join_timeout_;
  p.memory = std::move(m);
  TryRun(key);
}

void ReasonerStage::TryRun(const Key& key) {
  auto it = pending_.find(key);
  Pending& p = it->second;
  if (!p.encoded || (uses_memory_ && !p.memory)) return;
  service::TensorToMat(p.encoded->visual_tokens, &x_);
  service::TensorToMat(p.encoded->instruction_tokens, &prompt_);
  service::TensorToMat(p.encoded->state_tokens, &state_);  // validated in OnEncoded
  // The memory tensors as received ([0 x C] when the stage is off); the
  // weaver takes those the memory consumption weaves (eq. 9).
  m_short_.Resize(0, config_.llm.hidden);
  m_long_.Resize(0, config_.llm.hidden);
  if (uses_memory_) {
    if (memory_->WeavesVault(false)) service::TensorToMat(p.memory->memory_short, &m_short_);
    if (memory_->WeavesVault(true)) service::TensorToMat(p.memory->memory_long, &m_long_);
  }
  msg::ActionTokens out;
  out.episode_id = key.first;
  out.step = key.second;
  out.stamp_ns = p.encoded->stamp_ns;
  out.seed = p.encoded->seed;
  if (memory_->ToActionExpert()) {
    // The Table-4 ablations: S_t holds no memory; the memory service's rows
    // go on to the action expert unchanged (validated in OnMemory).
    out.memory_short = std::move(p.memory->memory_short);
    out.memory_long = std::move(p.memory->memory_long);
  } else {
    out.memory_short = Tensor::Zeros(DType::kF32, {0, static_cast<uint32_t>(config_.llm.hidden)});
    out.memory_long = out.memory_short;
  }
  pending_.erase(it);
  if (Status s = weaver_.ForwardStep(prompt_, x_, state_, m_short_, m_long_, &z_); !s.ok()) {
    return fail_(key.first, key.second, s);
  }
  out.action_tokens = service::MatToTensor(z_);
  replies_.Put(key.first, key.second, out);
  emit_(out);
}

void ReasonerStage::Tick(Clock::time_point now) {
  for (auto it = pending_.begin(); it != pending_.end();) {
    if (it->second.deadline > now) {
      ++it;
      continue;
    }
    const char* missing = it->second.encoded ? "MemoryTokens" : "EncodedObservation";
    fail_(it->first.first, it->first.second,
          {ErrorCode::kDeadlineExceeded, std::string("no ") + missing + " within " +
                                             std::to_string(join_timeout_.count()) + " ms"});
    it = pending_.erase(it);
  }
}

Status ReasonerStage::Warmup() {
  const int c = config_.llm.hidden;
  // The longest memory rows (weaver_raw: K units each), so scratch is sized once.
  nn::Mat prompt(12, c), x(config_.NumPatches(), c), st(config_.NumStateTokens(), c),
      ms(memory_->ReadRows(false).max, c), ml(memory_->ReadRows(true).max, c);
  return weaver_.ForwardStep(prompt, x, st, ms, ml, &z_);
}

void ReasonerStage::EndEpisode(int64_t episode_id) {
  replies_.Erase(episode_id);
  for (auto it = pending_.begin(); it != pending_.end();) {
    it = it->first.first == episode_id ? pending_.erase(it) : std::next(it);
  }
}

}  // namespace lamem::reasoner

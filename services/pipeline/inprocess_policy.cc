#include "services/pipeline/inprocess_policy.h"

#include <chrono>

namespace lamem::pipeline {
namespace {
using Clock = std::chrono::steady_clock;
double Ms(Clock::time_point a, Clock::time_point b) { return std::chrono::duration<double, std::milli>(b - a).count(); }
}  // namespace

Status InProcessPolicy::Create(const std::string& checkpoint_dir, const std::string& store_path,
                               std::unique_ptr<InProcessPolicy>* out) {
  std::unique_ptr<InProcessPolicy> p(new InProcessPolicy());
  p->ckpt_ = std::make_unique<weights::Checkpoint>();
  LAMEM_RETURN_IF_ERROR(weights::OpenCheckpoint(checkpoint_dir, p->ckpt_.get()));
  LAMEM_RETURN_IF_ERROR(encoder::EncoderStage::Create(*p->ckpt_, &p->encoder_));
  memory::MemoryDims dims;
  LAMEM_RETURN_IF_ERROR(memory::MemoryDims::FromConfig(p->ckpt_->config, &dims));
  std::unique_ptr<memory::MemoryModel> model;
  LAMEM_RETURN_IF_ERROR(memory::MemoryModel::Load(dims, *p->ckpt_->weights, &model));
  std::unique_ptr<memory::VaultStore> store;
  LAMEM_RETURN_IF_ERROR(memory::VaultStore::Open(store_path, false, &store));
  LAMEM_RETURN_IF_ERROR(memory::MemoryService::Create(p->ckpt_->config, std::move(model), std::move(store), {},
                                                      p.get(), &p->memory_));
  InProcessPolicy* self = p.get();
  LAMEM_RETURN_IF_ERROR(reasoner::ReasonerStage::Create(
      *p->ckpt_, std::chrono::milliseconds(3000), [self](const msg::ActionTokens& a) { self->tokens_out_ = a; },
      [self](int64_t e, int32_t t, const Status& s) { self->ReportError(e, t, s); }, &p->reasoner_));
  LAMEM_RETURN_IF_ERROR(action_expert::ActionExpertStage::Create(*p->ckpt_, &p->expert_));
  *out = std::move(p);
  return Status::Ok();
}

void InProcessPolicy::ReportError(int64_t episode, int32_t step, const Status& s) {
  msg::ServiceError e;
  e.episode_id = episode;
  e.step = step;
  e.stage = "inprocess";
  e.code = static_cast<int32_t>(s.code());
  e.message = s.message();
  errors_.push_back(std::move(e));
}

void InProcessPolicy::SendControl(int64_t episode_id, msg::EpisodeCommand command, int64_t seed,
                                  const std::string& instruction) {
  msg::EpisodeControl c;
  c.episode_id = episode_id;
  c.command = static_cast<uint8_t>(command);
  c.seed = seed;
  c.instruction = instruction;
  memory_->OnControl(c);
  if (command == msg::EpisodeCommand::kEnd) {
    encoder_->EndEpisode(episode_id);
    reasoner_->EndEpisode(episode_id);
    expert_->EndEpisode(episode_id);
  }
}

bool InProcessPolicy::Query(const msg::Observation& obs, robot::StepRecord* out,
                            std::vector<msg::ServiceError>* errors) {
  errors_.clear();
  memory_out_.reset();
  tokens_out_.reset();
  auto fail = [&] {
    if (errors) errors->insert(errors->end(), errors_.begin(), errors_.end());
    return false;
  };
  auto t0 = Clock::now();
  msg::EncodedObservation enc;
  if (Status s = encoder_->Process(obs, &enc); !s.ok()) {
    ReportError(obs.episode_id, obs.step, s);
    return fail();
  }
  auto t1 = Clock::now();
  if (reasoner_->uses_memory()) {
    memory_->OnEncoded(msg::EncodedObservation(enc), t1);
    if (!memory_out_) return fail();
  }
  auto t2 = Clock::now();
  reasoner_->OnEncoded(std::move(enc), t2);
  if (memory_out_) reasoner_->OnMemory(std::move(*memory_out_), t2);
  if (!tokens_out_) return fail();
  auto t3 = Clock::now();
  if (reasoner_->uses_memory()) memory_->OnActionTokens(msg::ActionTokens(*tokens_out_), t3);
  auto t4 = Clock::now();
  msg::ActionChunk chunk;
  if (Status s = expert_->Process(*tokens_out_, &chunk); !s.ok()) {
    ReportError(obs.episode_id, obs.step, s);
    return fail();
  }
  auto t5 = Clock::now();
  if (!errors_.empty()) return fail();
  times_ = {Ms(t0, t1), Ms(t1, t2), Ms(t2, t3), Ms(t3, t4), Ms(t4, t5)};
  out->step = obs.step;
  out->latency_ms = Ms(t0, t5);
  out->retries = 0;
  out->chunk = std::move(chunk);
  return true;
}

}  // namespace lamem::pipeline

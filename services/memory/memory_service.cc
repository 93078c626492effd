#include "services/memory/memory_service.h"

#include <set>

#include "common/log.h"
#include "common/service/tensor_mat.h"
#include "common/validate.h"

namespace lamem::memory {
namespace {

int64_t NowNs() {
  return std::chrono::duration_cast<std::chrono::nanoseconds>(std::chrono::system_clock::now().time_since_epoch())
      .count();
}

TensorSpec Rows(int64_t rows, int64_t cols) {
  TensorSpec s;
  s.dims = {rows, cols};
  return s;
}

}  // namespace

int ShardOf(int64_t episode_id, int num_shards) {
  if (num_shards <= 1) return 0;
  uint64_t x = static_cast<uint64_t>(episode_id);  // splitmix64 finaliser: well mixed, fixed forever
  x = (x ^ (x >> 30)) * 0xbf58476d1ce4e5b9ull;
  x = (x ^ (x >> 27)) * 0x94d049bb133111ebull;
  x ^= x >> 31;
  return static_cast<int>(x % static_cast<uint64_t>(num_shards));
}

MemoryService::MemoryService(const ModelConfig& c, std::unique_ptr<MemoryModel> model,
                             std::unique_ptr<VaultStore> store, MemoryServiceOptions o, MemoryOutbox* outbox)
    : config_(c), model_(std::move(model)), store_(std::move(store)), options_(o), outbox_(outbox),
      started_ns_(NowNs()) {
  dims_ = model_->dims();
}

Status MemoryService::Create(const ModelConfig& config, std::unique_ptr<MemoryModel> model,
                             std::unique_ptr<VaultStore> store, MemoryServiceOptions options, MemoryOutbox* outbox,
                             std::unique_ptr<MemoryService>* out) {
  if (options.num_shards < 1 || options.shard < 0 || options.shard >= options.num_shards) {
    return {ErrorCode::kInvalidArgument, "shard " + std::to_string(options.shard) + "/" +
                                             std::to_string(options.num_shards) + " is not a valid shard"};
  }
  if (options.num_replicas < 1 || options.replica < 0 || options.replica >= options.num_replicas) {
    return {ErrorCode::kInvalidArgument, "replica " + std::to_string(options.replica) + "/" +
                                             std::to_string(options.num_replicas) + " is not a valid replica"};
  }
  std::unique_ptr<MemoryService> s(
      new MemoryService(config, std::move(model), std::move(store), options, outbox));
  std::vector<int64_t> ids;
  LAMEM_RETURN_IF_ERROR(s->store_->ListEpisodes(&ids));
  for (int64_t id : s->store_->MissingEpisodes()) ids.push_back(id);
  if (!s->store_->commit_log_note().empty()) {
    log::Get()->warn("event=commit_log_incomplete what=\"{}\"", s->store_->commit_log_note());
  }
  for (int64_t id : ids) {
    if (!s->Owns(id)) continue;
    StoredEpisode e;
    Status st = s->store_->LoadEpisode(id, &e);
    if (st.code() == ErrorCode::kCorruptData || st.code() == ErrorCode::kDataLost) {
      // Quarantined: reported to whoever asks for it; the other episodes serve on.
      log::Event(spdlog::level::err, id, -1, "episode_quarantined", "code={} what=\"{}\"", ErrorCodeName(st.code()),
                 st.message());
      s->quarantined_.emplace(id, st);
      continue;
    }
    LAMEM_RETURN_IF_ERROR(st);
    if (!e.open) {
      s->closed_.insert(id);
      continue;
    }
    if (s->episodes_.size() >= s->options_.max_open_episodes) {
      s->evicted_.insert(id);  // beyond the cap: reloaded when asked for, room permitting
      continue;
    }
    LAMEM_RETURN_IF_ERROR(s->Reload(e));
  }
  *out = std::move(s);
  return Status::Ok();
}

Status MemoryService::Reload(const StoredEpisode& e) {
  Episode ep;
  ep.module = std::make_unique<MemoryModule>(model_.get());
  ep.seed = e.seed;
  ep.instruction = e.instruction;
  Status st = ep.module->Import(e.short_vault, e.long_vault, e.last_written_step);
  if (!st.ok()) return nn::WithContext(st, "reloading episode " + std::to_string(e.episode_id));
  ep.reloaded = true;
  log::Event(spdlog::level::info, e.episode_id, e.last_written_step, "episode_reloaded", "short={} long={}",
             ep.module->short_vault().size(), ep.module->long_vault().size());
  auto& ref = episodes_.emplace(e.episode_id, std::move(ep)).first->second;
  PublishState(e.episode_id, ref, true);  // where this store stands: the reasoner resends what is beyond
  return Status::Ok();
}

bool MemoryService::Refused(int64_t id, int32_t step) {
  auto q = quarantined_.find(id);
  if (q == quarantined_.end()) return false;
  if (replicated()) {
    // A peer may hold the episode intact: ask it, and let it answer meanwhile.
    const auto now = Clock::now();
    AskPeers(id, now);
    if (Asking(id, now)) {
      log::Event(spdlog::level::warn, id, step, "quarantined_request_left_to_peer", "code={}",
                 ErrorCodeName(q->second.code()));
      return true;
    }
  }
  outbox_->ReportError(id, step, q->second);
  return true;
}

MemoryService::Episode* MemoryService::FindOrReload(int64_t id, int32_t step, Clock::time_point now) {
  if (Episode* ep = Find(id)) {
    ep->last_active = now;
    return ep;
  }
  if (!evicted_.count(id)) return nullptr;
  if (episodes_.size() >= options_.max_open_episodes) {
    outbox_->ReportError(id, step, {ErrorCode::kResourceExhausted,
                                    "episode " + std::to_string(id) + " is idle-evicted and " +
                                        std::to_string(episodes_.size()) + " episodes are held, the cap "
                                        "(--max-open-episodes); end an episode first"});
    return nullptr;
  }
  StoredEpisode e;
  Status st = store_->LoadEpisode(id, &e);
  if (st.ok()) st = Reload(e);
  if (!st.ok()) {
    evicted_.erase(id);
    if (st.code() == ErrorCode::kCorruptData || st.code() == ErrorCode::kDataLost) quarantined_.emplace(id, st);
    outbox_->ReportError(id, step, st);
    return nullptr;
  }
  evicted_.erase(id);
  Episode* ep = Find(id);
  ep->last_active = now;
  return ep;
}

MemoryService::Episode* MemoryService::Find(int64_t id) {
  auto it = episodes_.find(id);
  return it == episodes_.end() ? nullptr : &it->second;
}

Status MemoryService::Persist(int64_t id, const Episode& ep, bool open) {
  StoredEpisode s;
  s.episode_id = id;
  s.open = open;
  s.last_written_step = ep.module->last_written_step();
  s.seed = ep.seed;
  s.instruction = ep.instruction;
  s.short_vault = ep.module->short_vault().Export();
  s.long_vault = ep.module->long_vault().Export();
  return store_->SaveEpisode(s);
}

void MemoryService::PublishState(int64_t id, const Episode& ep, bool open) {
  msg::VaultState v;
  v.episode_id = id;
  v.last_step = ep.module->last_written_step();
  v.stamp_ns = NowNs();
  ep.module->FillVaultState(&v);
  v.open = open;
  outbox_->PublishVaultState(v);
}

Status MemoryService::OpenEpisode(int64_t id, int64_t seed, const std::string& instruction) {
  Episode ep;
  ep.module = std::make_unique<MemoryModule>(model_.get());
  ep.seed = seed;
  ep.instruction = instruction;
  LAMEM_RETURN_IF_ERROR(Persist(id, ep, true));
  auto& ref = episodes_.emplace(id, std::move(ep)).first->second;
  PublishState(id, ref, true);
  return Status::Ok();
}

void MemoryService::OnControl(const msg::EpisodeControl& c) {
  if (!Owns(c.episode_id)) return;
  if (Buffer(c)) return;
  if (Status s = ValidateEpisodeStep(c.episode_id, 0); !s.ok()) {
    outbox_->ReportError(c.episode_id, -1, s);
    return;
  }
  if (Status s = ValidateEpisodeControl(c); !s.ok()) {
    outbox_->ReportError(c.episode_id, -1, s);
    return;
  }
  const auto cmd = static_cast<msg::EpisodeCommand>(c.command);
  if (quarantined_.count(c.episode_id)) {
    // Only a reset sent since this process found the damage counts: one
    // replayed from the control topic's history predates it.
    if (cmd != msg::EpisodeCommand::kReset || c.stamp_ns < started_ns_) {
      Refused(c.episode_id, -1);
      return;
    }
    // A reset starts the damaged episode afresh: its rows go (a copy of the
    // damaged store was kept before this process opened it).
    if (Status s = store_->EraseEpisode(c.episode_id); !s.ok()) {
      outbox_->ReportError(c.episode_id, -1, s);
      return;
    }
    quarantined_.erase(c.episode_id);
    if (Status s = OpenEpisode(c.episode_id, c.seed, c.instruction); !s.ok()) {
      outbox_->ReportError(c.episode_id, -1, s);
      return;
    }
    log::Event(spdlog::level::warn, c.episode_id, 0, "quarantine_cleared_by_reset", "");
    return;
  }
  // A start of an idle-evicted episode is a replay, like one of a held episode: nothing to reload.
  if (cmd == msg::EpisodeCommand::kStart && evicted_.count(c.episode_id)) return;
  const bool was_evicted = evicted_.count(c.episode_id) > 0;
  Episode* ep = FindOrReload(c.episode_id, -1, Clock::now());
  if (!ep && was_evicted) return;  // could not reload: reported (and quarantined if damaged)
  switch (cmd) {
    case msg::EpisodeCommand::kStart: {
      // A start for a known episode is a replay (transient-local control, or
      // a restart of this service): never reset it. Use kReset for that.
      if (ep || closed_.count(c.episode_id)) return;
      if (episodes_.size() >= options_.max_open_episodes) {
        outbox_->ReportError(c.episode_id, -1,
                             {ErrorCode::kResourceExhausted,
                              "start refused: " + std::to_string(episodes_.size()) +
                                  " episodes are open, the cap of this memory service (--max-open-episodes); "
                                  "end an episode first"});
        return;
      }
      if (Status s = OpenEpisode(c.episode_id, c.seed, c.instruction); !s.ok()) {
        outbox_->ReportError(c.episode_id, -1, s);
        return;
      }
      log::Event(spdlog::level::info, c.episode_id, 0, "episode_start", "instruction=\"{}\"", c.instruction);
      ReplayUnstarted(c.episode_id);  // what arrived before its start is served now
      return;
    }
    case msg::EpisodeCommand::kReset: {
      if (!ep) {
        outbox_->ReportError(c.episode_id, -1, {ErrorCode::kUnknownEpisode, "reset of an episode never started"});
        return;
      }
      ep->module->Reset();
      ep->last_reply.reset();
      ep->unit_by_step.clear();
      ep->parked_reads.clear();
      ep->parked_writes.clear();
      if (Status s = Persist(c.episode_id, *ep, true); !s.ok()) outbox_->ReportError(c.episode_id, -1, s);
      PublishState(c.episode_id, *ep, true);
      log::Event(spdlog::level::info, c.episode_id, 0, "episode_reset", "");
      return;
    }
    case msg::EpisodeCommand::kEnd: {
      if (!ep) return;  // already ended (a replay) or never ours
      if (Status s = Persist(c.episode_id, *ep, false); !s.ok()) outbox_->ReportError(c.episode_id, -1, s);
      PublishState(c.episode_id, *ep, false);
      log::Event(spdlog::level::info, c.episode_id, ep->module->last_written_step(), "episode_end", "short={} long={}",
                 ep->module->short_vault().size(), ep->module->long_vault().size());
      episodes_.erase(c.episode_id);
      closed_.insert(c.episode_id);
      return;
    }
  }
  outbox_->ReportError(c.episode_id, -1,
                       {ErrorCode::kInvalidArgument, "command: unknown code " + std::to_string(c.command)});
}

Status MemoryService::Validate(const msg::EncodedObservation& e) const {
  LAMEM_RETURN_IF_ERROR(ValidateEpisodeStep(e.episode_id, e.step));
  LAMEM_RETURN_IF_ERROR(ValidateTensor(e.visual_tokens, Rows(dims_.n_image_tokens, dims_.hidden), "visual_tokens"));
  TensorSpec instr = Rows(TensorSpec::kAnyDim, dims_.hidden);
  if (dims_.max_instruction_tokens > 0) instr.max_dim = static_cast<uint32_t>(dims_.max_instruction_tokens + 1);
  LAMEM_RETURN_IF_ERROR(ValidateTensor(e.instruction_tokens, instr, "instruction_tokens"));
  if (e.instruction_tokens.shape[0] == 0) return {ErrorCode::kInvalidArgument, "instruction_tokens: no tokens"};
  return Status::Ok();
}

Status MemoryService::ValidateTokens(const msg::ActionTokens& a) const {
  LAMEM_RETURN_IF_ERROR(ValidateEpisodeStep(a.episode_id, a.step));
  return ValidateTensor(a.action_tokens, Rows(dims_.n_action_tokens, dims_.hidden), "action_tokens");
}

void MemoryService::OnEncoded(msg::EncodedObservation&& e, Clock::time_point now) {
  if (!Owns(e.episode_id)) return;
  if (Buffer(e)) return;
  if (Status s = Validate(e); !s.ok()) {
    outbox_->ReportError(e.episode_id, e.step, s);
    return;
  }
  if (Refused(e.episode_id, e.step)) return;
  const bool was_evicted = evicted_.count(e.episode_id) > 0;
  Episode* ep = FindOrReload(e.episode_id, e.step, now);
  if (!ep) {
    if (was_evicted) return;  // could not reload: reported
    if (closed_.count(e.episode_id)) {
      if (!replicated())  // a replica's late copy of an input its peers served: nothing to answer
        outbox_->ReportError(e.episode_id, e.step, {ErrorCode::kUnknownEpisode, "episode has ended"});
      return;
    }
    if (!unstarted_.count(e.episode_id) && unstarted_.size() >= options_.max_open_episodes) {
      outbox_->ReportError(e.episode_id, e.step,
                           {ErrorCode::kResourceExhausted, std::to_string(unstarted_.size()) +
                                                               " episodes already wait for their start"});
      return;
    }
    auto& slot = unstarted_[e.episode_id];
    if (slot.size() >= kMaxParked) {
      outbox_->ReportError(e.episode_id, e.step,
                           {ErrorCode::kOutOfOrder, "too many observations waiting for the episode's start"});
      return;
    }
    slot.emplace(e.step, std::make_pair(std::move(e), now + options_.order_timeout));
    return;
  }
  Serve(*ep, std::move(e), now);
}

void MemoryService::Serve(Episode& ep, msg::EncodedObservation&& e, Clock::time_point now) {
  const int32_t last = ep.module->last_written_step();
  const int64_t id = e.episode_id;
  const int32_t t = e.step;
  if (t <= last || ep.unit_by_step.count(t)) {
    // A retry of a served step: answer exactly as the first time.
    if (ep.last_reply && ep.last_reply->step == t) {
      outbox_->PublishTokens(*ep.last_reply);
      return;
    }
    msg::MemoryTokens replay;
    bool found = false;
    Status s = store_->LoadReply(id, t, &replay, &found);
    if (s.ok() && found) {
      ep.last_reply = replay;
      outbox_->PublishTokens(replay);
      return;
    }
    if (s.ok() && replicated()) {
      // A replica that caught up past this step (or replays inputs it
      // buffered meanwhile): the peer that served it is ahead of this read.
      log::Event(spdlog::level::info, id, t, "stale_read_ignored", "last_written_step={}", last);
      return;
    }
    outbox_->ReportError(id, t, s.ok() ? Status(ErrorCode::kDuplicate, "step " + std::to_string(t) +
                                                                            " was already written to the vaults and "
                                                                            "its reply is no longer kept")
                                       : s);
    return;
  }
  if (t > last + 1) {
    // Step t-1's writes are not applied yet: wait for them (bounded).
    if (ep.parked_reads.size() >= kMaxParked) {
      outbox_->ReportError(id, t, {ErrorCode::kOutOfOrder, "too many steps waiting for earlier vault writes"});
      return;
    }
    ep.parked_reads.emplace(t, std::make_pair(std::move(e), now + options_.order_timeout));
    if (ep.reloaded) {  // the write this read waits for may have died with the previous process
      ep.reloaded = false;
      PublishState(id, ep, true);
    }
    return;
  }
  // t == last + 1: read the vaults holding steps < t (eq. 6-8).
  service::TensorToMat(e.visual_tokens, &x_);
  service::TensorToMat(e.instruction_tokens, &instr_);
  if (Status s = ep.module->Read(t, x_, instr_, &readout_); !s.ok()) {
    outbox_->ReportError(id, t, s);
    return;
  }
  // Curate now (eq. 3): the write of step t needs only this unit, and it is
  // stored with the reply, so X_t itself need not outlive this call.
  if (Status s = ep.module->Curate(t, x_, &unit_); !s.ok()) {
    outbox_->ReportError(id, t, s);
    return;
  }
  msg::MemoryTokens m;
  m.episode_id = id;
  m.step = t;
  m.stamp_ns = NowNs();
  m.memory_short = service::MatToTensor(readout_.m_short);
  m.memory_long = service::MatToTensor(readout_.m_long);
  m.trace = readout_.trace;
  if (Status s = store_->SaveReply(m, service::MatToTensor(unit_)); !s.ok()) {
    outbox_->ReportError(id, t, s);
    return;
  }
  ep.unit_by_step[t] = unit_;
  ep.last_reply = m;
  ++handled_;
  outbox_->PublishTokens(m);
  log::Event(spdlog::level::debug, id, t, "memory_read", "short={} long={}", m.trace.short_vault_size,
             m.trace.long_vault_size);
  Drain(ep, now);  // the write for t may already be waiting
}

void MemoryService::OnActionTokens(msg::ActionTokens&& a, Clock::time_point now) {
  if (!Owns(a.episode_id)) return;
  if (Buffer(a)) return;
  if (Status s = ValidateTokens(a); !s.ok()) {
    outbox_->ReportError(a.episode_id, a.step, s);
    return;
  }
  if (Refused(a.episode_id, a.step)) return;
  const bool was_evicted = evicted_.count(a.episode_id) > 0;
  Episode* ep = FindOrReload(a.episode_id, a.step, now);
  if (!ep) {
    if (was_evicted) return;  // could not reload: reported
    if (closed_.count(a.episode_id) && replicated()) return;  // a late copy, as for reads
    if (replicated() && !closed_.count(a.episode_id)) {
      auto& slot = unstarted_writes_[a.episode_id];
      if (slot.size() < kMaxParked && unstarted_writes_.size() <= options_.max_open_episodes) {
        const int32_t t = a.step;
        slot.emplace(t, std::make_pair(std::move(a), now + options_.order_timeout));
        return;
      }
      if (slot.empty()) unstarted_writes_.erase(a.episode_id);
    }
    outbox_->ReportError(a.episode_id, a.step,
                         {ErrorCode::kUnknownEpisode, closed_.count(a.episode_id) ? "episode has ended"
                                                                                  : "episode never started"});
    return;
  }
  if (a.step <= ep->module->last_written_step()) return;  // a repeat: the write is already applied
  if (ep->parked_writes.size() >= kMaxParked) {
    outbox_->ReportError(a.episode_id, a.step, {ErrorCode::kOutOfOrder, "too many vault writes waiting"});
    return;
  }
  const int32_t t = a.step;
  if (t == ep->module->last_written_step() + 1 && !ep->unit_by_step.count(t)) {
    // A resent write after a restart: its read was served by the previous
    // process, which stored the unit with the reply.
    if (Status s = RecoverUnit(*ep, a.episode_id, t); !s.ok()) {
      outbox_->ReportError(a.episode_id, t, s);
      return;
    }
  }
  ep->parked_writes.emplace(t, std::make_pair(std::move(a), now + options_.order_timeout));
  Drain(*ep, now);
}

Status MemoryService::RecoverUnit(Episode& ep, int64_t id, int32_t t) {
  msg::MemoryTokens reply;
  Tensor unit;
  bool found = false;
  LAMEM_RETURN_IF_ERROR(store_->LoadReply(id, t, &reply, &found, &unit));
  if (!found || (unit.shape.size() != 2 && dims_.m.use_short)) return Status::Ok();
  nn::Mat& u = ep.unit_by_step[t];
  if (unit.shape.size() == 2) {
    service::TensorToMat(unit, &u);
  } else {
    u.Resize(0, dims_.hidden);
  }
  ep.last_reply = std::move(reply);
  log::Event(spdlog::level::info, id, t, "write_recovered", "unit of X_t from the stored reply");
  return Status::Ok();
}

void MemoryService::ApplyWrite(Episode& ep, msg::ActionTokens&& a, Clock::time_point now) {
  const int64_t id = a.episode_id;
  const int32_t t = a.step;
  service::TensorToMat(a.action_tokens, &z_);
  if (Status s = ep.module->WriteUnits(t, ep.unit_by_step.at(t), z_); !s.ok()) {
    outbox_->ReportError(id, t, s);
    return;
  }
  ep.unit_by_step.erase(ep.unit_by_step.begin(), ep.unit_by_step.upper_bound(t));
  ep.reloaded = false;
  // Durable before anything that depends on it goes out.
  if (Status s = Persist(id, ep, true); !s.ok()) {
    outbox_->ReportError(id, t, s);
    return;
  }
  PublishState(id, ep, true);
  log::Event(spdlog::level::debug, id, t, "vault_write", "short={} long={}", ep.module->short_vault().size(),
             ep.module->long_vault().size());
}

void MemoryService::Drain(Episode& ep, Clock::time_point now) {
  for (bool progress = true; progress;) {
    progress = false;
    const int32_t next = ep.module->last_written_step() + 1;
    auto w = ep.parked_writes.find(next);
    if (w != ep.parked_writes.end() && ep.unit_by_step.count(next)) {
      msg::ActionTokens a = std::move(w->second.first);
      ep.parked_writes.erase(w);
      ApplyWrite(ep, std::move(a), now);
      progress = true;
      continue;
    }
    auto r = ep.parked_reads.find(next);
    if (r != ep.parked_reads.end() && !ep.unit_by_step.count(next)) {
      msg::EncodedObservation e = std::move(r->second.first);
      ep.parked_reads.erase(r);
      Serve(ep, std::move(e), now);  // Serve drains again itself
      return;
    }
  }
}

Status MemoryService::Warmup() {
  MemoryModule scratch(model_.get());
  nn::Mat x(dims_.n_image_tokens, dims_.hidden), instr(8, dims_.hidden), z(dims_.n_action_tokens, dims_.hidden);
  for (int32_t t = 0; t < 2; ++t) {  // step 1 reads a non-empty vault
    LAMEM_RETURN_IF_ERROR(scratch.Read(t, x, instr, &readout_));
    LAMEM_RETURN_IF_ERROR(scratch.Write(t, x, z));
  }
  return Status::Ok();
}

void MemoryService::ReplayUnstarted(int64_t id) {
  if (auto it = unstarted_.find(id); it != unstarted_.end()) {
    auto parked = std::move(it->second);
    unstarted_.erase(it);
    for (auto& [step, item] : parked) OnEncoded(std::move(item.first), item.second);
  }
  if (auto it = unstarted_writes_.find(id); it != unstarted_writes_.end()) {
    auto parked = std::move(it->second);
    unstarted_writes_.erase(it);
    for (auto& [step, item] : parked) OnActionTokens(std::move(item.first), item.second);
  }
}

void MemoryService::Tick(Clock::time_point now) {
  if (replicated()) {
    TickReplica(now);  // asks the peers about gaps before anything below expires
    if (catch_up_) return;
  }
  // Observations and (replicas) writes that waited their order_timeout for
  // their episode's start are answered.
  const auto expire = [&](auto& waiting) {
    for (auto it = waiting.begin(); it != waiting.end();) {
      if (Asking(it->first, now)) {  // a peer may know its start: wait for the answer
        ++it;
        continue;
      }
      auto& steps = it->second;
      for (auto s = steps.begin(); s != steps.end();) {
        if (s->second.second <= now) {
          outbox_->ReportError(it->first, s->first, {ErrorCode::kUnknownEpisode, "episode never started"});
          s = steps.erase(s);
        } else {
          ++s;
        }
      }
      it = steps.empty() ? waiting.erase(it) : std::next(it);
    }
  };
  expire(unstarted_);
  expire(unstarted_writes_);
  for (auto& [id, ep] : episodes_) {
    if (Asking(id, now)) continue;  // a peer's state may fill the gap: wait for its answer
    bool nack = false;
    for (auto r = ep.parked_reads.begin(); r != ep.parked_reads.end();) {
      if (r->second.second <= now) {
        outbox_->ReportError(id, r->first,
                             {ErrorCode::kOutOfOrder, "step " + std::to_string(r->first) + " waited " +
                                                          std::to_string(options_.order_timeout.count()) +
                                                          " ms for step " + std::to_string(r->first - 1) +
                                                          "'s vault writes"});
        r = ep.parked_reads.erase(r);
        nack = true;
      } else {
        ++r;
      }
    }
    for (auto w = ep.parked_writes.begin(); w != ep.parked_writes.end();) {
      if (w->second.second <= now) {
        outbox_->ReportError(id, w->first,
                             {ErrorCode::kDeadlineExceeded, "action tokens of step " + std::to_string(w->first) +
                                                                " waited for that step's visual tokens"});
        w = ep.parked_writes.erase(w);
      } else {
        ++w;
      }
    }
    if (nack) PublishState(id, ep, true);  // asks again for the write the expired read waited for
  }
  if (options_.idle_timeout.count() > 0) {
    for (auto it = episodes_.begin(); it != episodes_.end();) {
      Episode& ep = it->second;
      if (ep.parked_reads.empty() && ep.parked_writes.empty() && ep.unit_by_step.empty() &&
          now - ep.last_active >= options_.idle_timeout) {
        // Everything it holds is in the store already (every write is committed before it is acknowledged).
        log::Event(spdlog::level::info, it->first, ep.module->last_written_step(), "episode_evicted",
                   "idle_ms={}", std::chrono::duration_cast<std::chrono::milliseconds>(now - ep.last_active).count());
        evicted_.insert(it->first);
        it = episodes_.erase(it);
      } else {
        ++it;
      }
    }
  }
}

}  // namespace lamem::memory

// MemoryService, replicas: the start-up catch-up, the questions a gap asks
// the peers, and the installation of their answers (memory_service.h,
// "Replicas"). Runs on the service's one worker thread like the rest.
#include <utility>

#include "common/log.h"
#include "common/service/runtime.h"
#include "services/memory/memory_service.h"

namespace lamem::memory {
namespace {

// Beyond this many buffered inputs the catch-up ends early: serving from the
// own store (and asking about gaps) beats holding requests without bound.
constexpr size_t kMaxBuffered = 4096;
// How often the start-up question is repeated: it is lost if no peer's
// reader had matched this replica's writer yet (a volatile topic).
constexpr std::chrono::milliseconds kAskAgain{500};

msg::MemorySync Header(const MemoryServiceOptions& o, int64_t episode_id) {
  msg::MemorySync m;
  m.episode_id = episode_id;
  m.stamp_ns = service::NowNs();
  m.requester = o.instance_id;
  m.shard = o.shard;
  m.num_shards = o.num_shards;
  m.replica = o.replica;
  return m;
}

}  // namespace

void MemoryService::BeginCatchUp(Clock::time_point now) {
  if (!replicated()) return;
  catch_up_ = true;
  busy_peers_.clear();
  catch_up_deadline_ = now + options_.catch_up_timeout;
  catch_up_next_ask_ = now;  // Tick asks
  log::Get()->info("event=catch_up_begin replica={}/{} timeout_ms={}", options_.replica, options_.num_replicas,
                   options_.catch_up_timeout.count());
}

bool MemoryService::MayBuffer() {
  if (!catch_up_) return false;
  if (buffered_.size() < kMaxBuffered) return true;
  FinishCatchUp(Clock::now(), "input buffer full");
  return false;
}

bool MemoryService::Buffer(const msg::EpisodeControl& c) {
  if (!MayBuffer()) return false;
  buffered_.push_back({0, c, {}, {}});
  return true;
}

bool MemoryService::Buffer(msg::EncodedObservation& e) {
  if (!MayBuffer()) return false;
  buffered_.push_back({1, {}, std::move(e), {}});
  return true;
}

bool MemoryService::Buffer(msg::ActionTokens& a) {
  if (!MayBuffer()) return false;
  buffered_.push_back({2, {}, {}, std::move(a)});
  return true;
}

void MemoryService::FinishCatchUp(Clock::time_point now, const char* why) {
  catch_up_ = false;
  std::vector<BufferedInput> inputs = std::move(buffered_);
  buffered_.clear();
  log::Get()->info("event=caught_up why=\"{}\" buffered={} open_episodes={} quarantined={}", why, inputs.size(),
                   episodes_.size(), quarantined_.size());
  // In arrival order, as if they came now: what the snapshots already hold
  // is a repeat (answered from the store, or ignored).
  for (auto& b : inputs) {
    switch (b.kind) {
      case 0: OnControl(b.control); break;
      case 1: OnEncoded(std::move(b.encoded), now); break;
      default: OnActionTokens(std::move(b.tokens), now); break;
    }
  }
}

bool MemoryService::Asking(int64_t id, Clock::time_point now) const {
  auto it = asked_until_.find(id);
  return it != asked_until_.end() && it->second > now;
}

void MemoryService::AskPeers(int64_t id, Clock::time_point now) {
  if (!replicated()) return;
  // One question per episode per 2 x sync_timeout: an unanswered one leaves
  // a window in which the ordinary timeouts (and their errors) apply.
  auto last = last_ask_.find(id);
  if (last != last_ask_.end() && now - last->second < 2 * options_.sync_timeout) return;
  last_ask_[id] = now;
  asked_until_[id] = now + options_.sync_timeout;
  outbox_->PublishSyncRequest(Header(options_, id));
  log::Event(spdlog::level::info, id, -1, "sync_asked", "replica={}/{}", options_.replica, options_.num_replicas);
}

void MemoryService::TickReplica(Clock::time_point now) {
  if (catch_up_) {
    if (now >= catch_up_deadline_) {
      FinishCatchUp(now, "no peer replica answered: serving from this replica's own store");
    } else if (now >= catch_up_next_ask_) {
      outbox_->PublishSyncRequest(Header(options_, -1));
      catch_up_next_ask_ = now + kAskAgain;
    }
    return;
  }
  // A request parked for gap_after is a gap, not a reordering: ask.
  const auto waited = [&](Clock::time_point deadline) {
    return deadline - options_.order_timeout + options_.gap_after <= now;
  };
  for (auto& [id, ep] : episodes_) {
    // A read parked for a later step while the observation of the next
    // step never came is a certain gap, not a reordering: one writer's
    // samples of an episode arrive in order, so that observation is lost
    // to this replica (the writer's history moved past it, or this reader
    // matched after it). Ask now: the peer that has it may not live long.
    const int32_t next = ep.module->last_written_step() + 1;
    bool gap = !ep.parked_reads.empty() && !ep.unit_by_step.count(next);
    for (const auto& [t, r] : ep.parked_reads) gap |= waited(r.second);
    for (const auto& [t, w] : ep.parked_writes) gap |= waited(w.second);
    if (gap) AskPeers(id, now);
  }
  for (const auto& [id, steps] : unstarted_writes_) {
    bool gap = false;
    for (const auto& [t, w] : steps) gap |= waited(w.second);
    if (gap) AskPeers(id, now);
  }
  for (const auto& [id, steps] : unstarted_) {
    bool gap = false;
    for (const auto& [t, e] : steps) gap |= waited(e.second);
    if (gap) AskPeers(id, now);
  }
  for (auto it = last_ask_.begin(); it != last_ask_.end();) {
    if (now - it->second < 2 * options_.sync_timeout) {
      ++it;
      continue;
    }
    asked_until_.erase(it->first);
    it = last_ask_.erase(it);
  }
}

void MemoryService::OnSyncRequest(const msg::MemorySync& r) {
  if (!replicated() || r.shard != options_.shard || r.num_shards != options_.num_shards ||
      r.replica == options_.replica) {
    return;
  }
  if (catch_up_) {
    // Not yet the shard's state: only say so, so that replicas started
    // together need not wait out catch_up_timeout for each other.
    if (r.episode_id == -1) {
      msg::MemorySync busy = Header(options_, -1);
      busy.requester = r.requester;
      busy.found = false;
      outbox_->PublishSync(busy);
    }
    return;
  }
  std::vector<int64_t> ids;
  if (r.episode_id == -1) {
    for (const auto& [id, ep] : episodes_) ids.push_back(id);
    ids.insert(ids.end(), evicted_.begin(), evicted_.end());
  } else if (Owns(r.episode_id)) {
    ids.push_back(r.episode_id);
  }
  int sent = 0;
  for (int64_t id : ids) {
    msg::MemorySync m = Header(options_, id);
    m.requester = r.requester;
    std::string snap;
    Status st = quarantined_.count(id) ? quarantined_.at(id) : store_->ExportEpisode(id, &snap, &m.last_step);
    m.found = st.ok();
    if (st.ok()) {
      m.snapshot.assign(snap.begin(), snap.end());
      ++sent;
    } else if (st.code() != ErrorCode::kUnknownEpisode) {
      log::Event(spdlog::level::warn, id, -1, "sync_not_answered", "code={} what=\"{}\"", ErrorCodeName(st.code()),
                 st.message());
    }
    if (m.found || r.episode_id != -1) outbox_->PublishSync(m);  // a question about one episode is always answered
  }
  if (r.episode_id == -1) {
    msg::MemorySync done = Header(options_, -1);
    done.requester = r.requester;
    done.found = true;
    outbox_->PublishSync(done);
  }
  log::Get()->info("event=sync_answered ep={} replica={} requester={} snapshots={}", r.episode_id, r.replica,
                   r.requester, sent);
}

void MemoryService::OnSync(msg::MemorySync&& s, Clock::time_point now) {
  if (!replicated() || s.requester != options_.instance_id || s.shard != options_.shard ||
      s.num_shards != options_.num_shards || s.replica == options_.replica) {
    return;
  }
  if (s.episode_id == -1) {  // the end of a peer's answer to "every open episode"
    if (!catch_up_) return;
    if (s.found) return FinishCatchUp(now, "a peer replica answered");
    busy_peers_.insert(s.replica);  // that peer is catching up itself
    if (static_cast<int>(busy_peers_.size()) >= options_.num_replicas - 1) {
      FinishCatchUp(now, "every peer replica is catching up too: serving from this replica's own store");
    }
    return;
  }
  asked_until_.erase(s.episode_id);
  if (s.found) Install(std::move(s), now);
}

void MemoryService::Install(msg::MemorySync&& s, Clock::time_point now) {
  const int64_t id = s.episode_id;
  if (!Owns(id) || closed_.count(id)) return;  // an ended episode has nothing more to serve
  const std::string blob(s.snapshot.begin(), s.snapshot.end());
  VaultStore::SnapshotInfo info;
  Status st = VaultStore::CheckSnapshot(blob, &info);
  if (st.ok() && info.episode_id != id) st = {ErrorCode::kCorruptData, "snapshot of another episode"};
  if (!st.ok()) {
    log::Event(spdlog::level::err, id, -1, "sync_rejected", "from_replica={} code={} what=\"{}\"", s.replica,
               ErrorCodeName(st.code()), st.message());
    return;
  }
  // Installed only when ahead of this replica's own state: equal state is
  // already here, and an older one would undo writes.
  Episode* ep = Find(id);
  bool ahead = quarantined_.count(id) > 0 || (!ep && !evicted_.count(id));
  if (ep) {
    const int32_t last = ep->module->last_written_step();
    ahead = info.last_written_step > last ||
            (info.last_written_step == last && info.reply_step == last + 1 && !ep->unit_by_step.count(last + 1)) ||
            (info.last_written_step == last && !info.open);
  } else if (evicted_.count(id)) {
    StoredEpisode own;
    ahead = !store_->LoadEpisode(id, &own).ok() || info.last_written_step > own.last_written_step;
  }
  if (!ahead) return;
  int64_t got = 0;
  StoredEpisode e;
  st = store_->ImportEpisode(blob, &got);
  if (st.ok()) st = store_->LoadEpisode(id, &e);  // the committed rows read back and checked
  if (!st.ok()) {
    log::Event(spdlog::level::err, id, -1, "sync_install_failed", "code={} what=\"{}\"", ErrorCodeName(st.code()),
               st.message());
    return;
  }
  std::map<int32_t, std::pair<msg::EncodedObservation, Clock::time_point>> reads;
  std::map<int32_t, std::pair<msg::ActionTokens, Clock::time_point>> writes;
  if (ep) {
    reads = std::move(ep->parked_reads);
    writes = std::move(ep->parked_writes);
  }
  episodes_.erase(id);
  evicted_.erase(id);
  quarantined_.erase(id);
  log::Event(spdlog::level::warn, id, e.last_written_step, "episode_installed_from_peer",
             "from_replica={} reply_step={} open={} parked_reads={} parked_writes={}", s.replica, info.reply_step,
             e.open, reads.size(), writes.size());
  if (!e.open) {
    closed_.insert(id);
    unstarted_.erase(id);
    unstarted_writes_.erase(id);
    return;
  }
  if (st = Reload(e); !st.ok()) {
    log::Event(spdlog::level::err, id, -1, "sync_install_failed", "what=\"{}\"", st.message());
    return;
  }
  Episode& ref = *Find(id);
  ref.last_active = now;
  if (Status u = RecoverUnit(ref, id, e.last_written_step + 1); !u.ok()) {
    log::Event(spdlog::level::err, id, e.last_written_step + 1, "sync_install_failed", "what=\"{}\"", u.message());
  }
  const int32_t last = e.last_written_step;
  for (auto& [t, w] : writes)
    if (t > last) ref.parked_writes.emplace(t, std::move(w));  // at or below: applied by the peer already
  std::vector<msg::EncodedObservation> now_servable;
  for (auto& [t, r] : reads) {
    if (t > last + 1) {
      ref.parked_reads.emplace(t, std::move(r));
    } else {
      now_servable.push_back(std::move(r.first));
    }
  }
  for (auto& r : now_servable) Serve(ref, std::move(r), now);  // a replay, or the read of last + 1
  Drain(ref, now);
  ReplayUnstarted(id);
}

}  // namespace lamem::memory

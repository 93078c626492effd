// MemoryService: the memory stage's logic, independent of the transport.
//
// It owns one MemoryModule per open episode, the VaultStore that makes them
// durable, and the ordering rules DDS does not give across topics:
//  * a read for step t (EncodedObservation) is served only once step t-1's
//    writes (ActionTokens(t-1)) are applied; it waits up to `order_timeout`,
//    then fails with OUT_OF_ORDER;
//  * a write for step t needs X_t from step t's EncodedObservation; it waits
//    for it up to `order_timeout`;
//  * every write is committed to the store, then VaultState goes out, and
//    only then may a read for step t+1 be served;
//  * a write that a restart lost (ActionTokens(t) delivered to the killed
//    process) is asked for again: VaultState goes out at reload, when the
//    first read after the reload waits, and when any read's wait expires;
//    the reasoner resends what it holds beyond last_step. The unit of X_t
//    such a write needs is kept with the stored reply of step t;
//  * a repeated read of a served step is answered with the same MemoryTokens
//    (kept in the store, so also after a restart); a repeated write is ignored.
// Episodes are created by EpisodeControl(start); an observation of an episode
// that never started waits `order_timeout` for its start (DDS may deliver the
// control after the data), then fails with UNKNOWN_EPISODE. On construction
// every open episode in the store is reloaded, so a killed and restarted
// service carries on exactly where the store says it was.
// Shard filter: with shard i of N, episodes whose ShardOf(id, N) != i are
// ignored entirely (another process serves them).
// Quarantine: an episode the store cannot give back intact (kCorruptData: a
// record fails its checksum; kDataLost: the store is behind its commit log)
// is not loaded; every request for it is answered with that error, every
// other episode is served. A reset of it sent after this service started
// starts it afresh (its rows are erased: the caller keeps a copy of a
// damaged store first, memory_main.cc); a replayed older reset does not.
// Bounds: at most `max_open_episodes` episodes are held in memory (a start,
// or a reload, beyond it is answered RESOURCE_EXHAUSTED), as many may wait
// for their start; an open episode idle for `idle_timeout` is dropped from
// memory (not ended: the store keeps it, the next request reloads it).
//
// Replicas (num_replicas > 1, memory_service_sync.cc): R processes serve
// the same shard from the same inputs and, the memory being deterministic,
// publish identical answers; the reasoner takes the first. A replica catches
// up by state transfer (MemorySync, idl/lamem.idl):
//  * at start (BeginCatchUp) it asks its peers for every open episode and
//    only buffers inputs until one live peer has answered (or every peer
//    answered that it is catching up too, or catch_up_timeout passed: then
//    it serves from its own store as R=1 does); it installs every snapshot
//    that is ahead of its own state, then replays the buffer;
//  * a gap (a read or write parked for gap_after, a read parked for a later
//    step while the next step's observation never came: lost, since one
//    writer's samples arrive in order, so asked at once; an observation of
//    an episode it never saw start, a quarantined episode) asks the peers
//    for that one episode; an answer ahead of it is checked, committed to its
//    store and installed, and what was parked is served from there;
//  * while such a question is open (sync_timeout) the replica says nothing
//    for that episode: no OUT_OF_ORDER, DEADLINE_EXCEEDED, UNKNOWN_EPISODE,
//    CORRUPT_DATA or DATA_LOST that its peer would not also give. A read of
//    a step before the one it last served is ignored (logged), not answered
//    DUPLICATE: the peer that served it is ahead. Unanswered (no peer, or
//    none ahead), it behaves exactly as a single memory service.
// At most kMaxParked reads and as many writes wait per episode: enough for a
// replica whose DDS delivers a loaded host's large EncodedObservations a
// second or more after the small ActionTokens (replication_test on 2 busy
// cores), since a write refused there is lost for good once its peer dies.
// A late input of an ended episode is an error with R = 1 and ignored by a
// replica (its peers served it); a replica parks a write of an episode whose
// start it has not seen yet, as it parks observations.
// Outputs go through MemoryOutbox. Thread-safety: none; the memory service
// executable calls every method from its one worker thread.
#pragma once

#include <chrono>
#include <cstdint>
#include <map>
#include <memory>
#include <optional>
#include <set>
#include <string>
#include <vector>

#include "common/model/config.h"
#include "common/messages.h"
#include "common/status.h"
#include "services/memory/memory_module.h"
#include "services/memory/vault_store.h"

namespace lamem::memory {

class MemoryOutbox {
 public:
  virtual ~MemoryOutbox() = default;
  virtual void PublishTokens(const msg::MemoryTokens& m) = 0;
  virtual void PublishVaultState(const msg::VaultState& v) = 0;
  virtual void ReportError(int64_t episode, int32_t step, const Status& s) = 0;
  // Replicas only: lamem/memory_sync_request and lamem/memory_sync.
  virtual void PublishSyncRequest(const msg::MemorySync&) {}
  virtual void PublishSync(const msg::MemorySync&) {}
};

inline constexpr size_t kMaxParked = 32;

struct MemoryServiceOptions {
  std::chrono::milliseconds order_timeout{3000};
  int shard = 0;
  int num_shards = 1;
  size_t max_open_episodes = 256;          // ~355 KB each at the tiny checkpoint's sizes
  std::chrono::milliseconds idle_timeout{0};  // 0: never evicted for idleness
  // Replica `replica` of `num_replicas` of this shard (1: not replicated).
  int replica = 0;
  int num_replicas = 1;
  int64_t instance_id = 1;  // names this process's sync requests (unique per process)
  std::chrono::milliseconds gap_after{400};          // a parked request this old asks a peer
  std::chrono::milliseconds sync_timeout{1500};      // how long a peer has to answer one episode
  std::chrono::milliseconds catch_up_timeout{10000};  // at start: how long to wait for a live peer
};

// The shard that serves an episode (a fixed hash, stable across versions).
int ShardOf(int64_t episode_id, int num_shards);

class MemoryService {
 public:
  using Clock = std::chrono::steady_clock;

  // Reloads every open episode of `store`; fails on a corrupt store.
  static Status Create(const ModelConfig& config, std::unique_ptr<MemoryModel> model,
                       std::unique_ptr<VaultStore> store, MemoryServiceOptions options, MemoryOutbox* outbox,
                       std::unique_ptr<MemoryService>* out);

  void OnControl(const msg::EpisodeControl& c);
  void OnEncoded(msg::EncodedObservation&& e, Clock::time_point now = Clock::now());
  void OnActionTokens(msg::ActionTokens&& a, Clock::time_point now = Clock::now());
  // Fails requests whose wait expired. Call every few tens of milliseconds.
  void Tick(Clock::time_point now = Clock::now());
  // Reads and writes a scratch MemoryModule once (nothing is stored).
  Status Warmup();
  // Replicas: asks the peers for every open episode and buffers inputs until
  // one answers or catch_up_timeout passes. A no-op with one replica.
  void BeginCatchUp(Clock::time_point now = Clock::now());
  void OnSyncRequest(const msg::MemorySync& r);
  void OnSync(msg::MemorySync&& s, Clock::time_point now = Clock::now());
  bool replicated() const { return options_.num_replicas > 1; }
  bool catching_up() const { return catch_up_; }

  bool Owns(int64_t episode_id) const { return ShardOf(episode_id, options_.num_shards) == options_.shard; }
  size_t open_episodes() const { return episodes_.size(); }
  uint64_t handled() const { return handled_; }
  // Episodes refused at reload, with why (CORRUPT_DATA or DATA_LOST).
  const std::map<int64_t, Status>& quarantined() const { return quarantined_; }

 private:
  struct Episode {
    std::unique_ptr<MemoryModule> module;
    int64_t seed = 0;
    std::string instruction;
    std::optional<msg::MemoryTokens> last_reply;
    // The curator's unit of each read step whose write is pending (also kept
    // with the stored reply, so a restarted service finds it there).
    std::map<int32_t, nn::Mat> unit_by_step;
    // Reloaded after a restart and not written since: the first read that
    // has to wait for a write republishes VaultState, which tells the
    // reasoner to send the write it may have lost (UnackedWrites).
    bool reloaded = false;
    std::map<int32_t, std::pair<msg::EncodedObservation, Clock::time_point>> parked_reads;
    std::map<int32_t, std::pair<msg::ActionTokens, Clock::time_point>> parked_writes;
    Clock::time_point last_active = Clock::now();
  };

  MemoryService(const ModelConfig& c, std::unique_ptr<MemoryModel> model, std::unique_ptr<VaultStore> store,
                MemoryServiceOptions o, MemoryOutbox* outbox);
  Status Validate(const msg::EncodedObservation& e) const;
  Status ValidateTokens(const msg::ActionTokens& a) const;
  Episode* Find(int64_t id);
  // Find(), reloading an idle-evicted episode from the store; reports why not.
  Episode* FindOrReload(int64_t id, int32_t step, Clock::time_point now);
  Status Reload(const StoredEpisode& e);
  bool Refused(int64_t id, int32_t step);  // quarantined: answered with its error
  Status OpenEpisode(int64_t id, int64_t seed, const std::string& instruction);
  void Serve(Episode& ep, msg::EncodedObservation&& e, Clock::time_point now);
  void ApplyWrite(Episode& ep, msg::ActionTokens&& a, Clock::time_point now);
  void Drain(Episode& ep, Clock::time_point now);  // serves whatever became possible
  // Puts the unit of X_t kept with the stored reply of step t (a restart or
  // a state transfer between the read and the write) into unit_by_step, if
  // the store has it.
  Status RecoverUnit(Episode& ep, int64_t id, int32_t t);
  // Replicas (memory_service_sync.cc).
  // While catching up: keeps the input for later (true) or not (false);
  // a full buffer ends the catch-up (MayBuffer).
  bool MayBuffer();
  bool Buffer(const msg::EpisodeControl& c);
  bool Buffer(msg::EncodedObservation& e);
  bool Buffer(msg::ActionTokens& a);
  void FinishCatchUp(Clock::time_point now, const char* why);
  void AskPeers(int64_t id, Clock::time_point now);  // rate-limited per episode
  bool Asking(int64_t id, Clock::time_point now) const;
  void Install(msg::MemorySync&& s, Clock::time_point now);
  void TickReplica(Clock::time_point now);
  Status Persist(int64_t id, const Episode& ep, bool open);
  void PublishState(int64_t id, const Episode& ep, bool open);

  ModelConfig config_;
  MemoryDims dims_;
  std::unique_ptr<MemoryModel> model_;
  std::unique_ptr<VaultStore> store_;
  MemoryServiceOptions options_;
  MemoryOutbox* outbox_;
  std::map<int64_t, Episode> episodes_;
  std::map<int64_t, std::map<int32_t, std::pair<msg::EncodedObservation, Clock::time_point>>> unstarted_;
  // Replicas only: writes of an episode whose start has not arrived yet (a
  // peer served its read first); applied at the start, or at an install.
  std::map<int64_t, std::map<int32_t, std::pair<msg::ActionTokens, Clock::time_point>>> unstarted_writes_;
  // Feeds what waited for episode `id` to exist (observations, then writes).
  void ReplayUnstarted(int64_t id);
  std::set<int64_t> closed_;  // ended episodes (kept in the store for inspection)
  std::set<int64_t> evicted_;  // open in the store, dropped from memory for idleness
  std::map<int64_t, Status> quarantined_;
  MemoryReadout readout_;
  nn::Mat x_, instr_, z_, unit_;
  uint64_t handled_ = 0;
  int64_t started_ns_ = 0;  // a reset older than this is a replay (quarantine)
  // Replicas: the start-up catch-up and the open questions to the peers.
  struct BufferedInput {
    int kind;  // 0 control, 1 encoded, 2 tokens
    msg::EpisodeControl control;
    msg::EncodedObservation encoded;
    msg::ActionTokens tokens;
  };
  bool catch_up_ = false;
  Clock::time_point catch_up_deadline_, catch_up_next_ask_;
  std::vector<BufferedInput> buffered_;
  std::set<int32_t> busy_peers_;  // replicas that answered: catching up themselves
  std::map<int64_t, Clock::time_point> asked_until_;  // episode -> when its peers' answer is overdue
  std::map<int64_t, Clock::time_point> last_ask_;
};

}  // namespace lamem::memory

// lamem-memory: the memory service executable. Wires MemoryService to the
// transport: EncodedObservation, ActionTokens and EpisodeControl in;
// MemoryTokens, VaultState, ServiceError and Heartbeat out; with --replica
// j/R (R > 1) also MemorySync requests and answers between the replicas of
// its shard. All model and store work runs on one worker thread
// (WorkQueue); DDS callbacks only post.
//
//   lamem-memory --checkpoint DIR --data-dir DIR [--shard i/N] [--replica j/R] [--vendor ...]
//
// Store file: <data-dir>/vaults-shard<i>of<N>.db for replica 0 (so adding
// replicas keeps a running shard's store), vaults-shard<i>of<N>-replica<j>.db
// for replica j > 0; replicas on one host may share a data dir.
#include <sys/stat.h>

#include <atomic>
#include <random>
#include <thread>

#include "common/service/openmp_env.h"
#include "common/log.h"
#include "common/model/checkpoint.h"
#include "common/service/cli.h"
#include "common/service/runtime.h"
#include "common/service/episode_activity.h"
#include "common/service/host.h"
#include "common/service/work_queue.h"
#include "common/transport/topics.h"
#include "services/memory/memory_service.h"
#include "services/memory/store_precheck.h"

namespace {

using namespace lamem;

class TransportOutbox : public memory::MemoryOutbox {
 public:
  TransportOutbox(service::Runtime& rt, bool replicated)
      : rt_(rt),
        tokens_(rt.participant().CreateWriter<msg::MemoryTokens>(topics::kMemoryTokens.name, topics::kMemoryTokens.qos)),
        state_(rt.participant().CreateWriter<msg::VaultState>(topics::kVaultState.name, topics::kVaultState.qos)) {
    if (!replicated) return;
    ask_ = rt.participant().CreateWriter<msg::MemorySync>(topics::kMemorySyncRequest.name,
                                                          topics::kMemorySyncRequest.qos);
    answer_ = rt.participant().CreateWriter<msg::MemorySync>(topics::kMemorySync.name, topics::kMemorySync.qos);
  }
  void PublishSyncRequest(const msg::MemorySync& r) override {
    if (ask_) ask_->Write(r);
  }
  void PublishSync(const msg::MemorySync& s) override {
    if (answer_) answer_->Write(s);
  }
  void PublishTokens(const msg::MemoryTokens& m) override {
    tokens_->Write(m);
    rt_.CountHandled();
  }
  void PublishVaultState(const msg::VaultState& v) override { state_->Write(v); }
  void ReportError(int64_t episode, int32_t step, const Status& s) override { rt_.ReportError(episode, step, s); }

 private:
  service::Runtime& rt_;
  std::unique_ptr<transport::Writer<msg::MemoryTokens>> tokens_;
  std::unique_ptr<transport::Writer<msg::VaultState>> state_;
  std::unique_ptr<transport::Writer<msg::MemorySync>> ask_, answer_;
};

bool ParseShard(const std::string& s, int* i, int* n) {
  auto slash = s.find('/');
  if (slash == std::string::npos) return false;
  try {
    *i = std::stoi(s.substr(0, slash));
    *n = std::stoi(s.substr(slash + 1));
  } catch (...) {
    return false;
  }
  return *n >= 1 && *i >= 0 && *i < *n;
}

}  // namespace

int main(int argc, char** argv) {
  service::EnsurePassiveOpenMP(argv);
  CLI::App app{"lamem-memory: curator, vaults, seeker and condenser as a service"};
  service::CommonFlags flags;
  flags.Add(app, true);
  flags.AddEpisodeBounds(app);
  std::string data_dir = "var/memory", shard = "0/1", replica = "0/1";
  int order_timeout_ms = 3000;
  bool full_sync = false;
  size_t queue_capacity = 1024;
  app.add_option("--data-dir", data_dir, "directory of the vault store")->envname("LAMEM_MEMORY_DATA");
  app.add_option("--shard", shard, "serve shard i of N: episodes whose id hashes to i")->envname("LAMEM_MEMORY_SHARD");
  app.add_option("--replica", replica, "replica j of R of this shard: R processes serve it from the same inputs")
      ->envname("LAMEM_MEMORY_REPLICA");
  app.add_option("--order-timeout-ms", order_timeout_ms, "how long step t waits for step t-1's vault writes");
  app.add_flag("--full-sync", full_sync, "fsync every commit (survives power loss, slower)");
  app.add_option("--queue-capacity", queue_capacity, "requests waiting for the worker; an overflow drops the oldest and answers it UNAVAILABLE")
      ->check(CLI::Range(size_t{1}, size_t{1} << 20));
  CLI11_PARSE(app, argc, argv);

  memory::MemoryServiceOptions options;
  if (!ParseShard(shard, &options.shard, &options.num_shards)) {
    std::fprintf(stderr, "--shard: expected i/N with 0 <= i < N, got '%s'\n", shard.c_str());
    return 2;
  }
  if (!ParseShard(replica, &options.replica, &options.num_replicas)) {
    std::fprintf(stderr, "--replica: expected j/R with 0 <= j < R, got '%s'\n", replica.c_str());
    return 2;
  }
  std::random_device rd;  // names this process's sync requests: a restart is a new asker
  options.instance_id = static_cast<int64_t>((uint64_t{rd()} << 31) ^ rd());
  options.order_timeout = std::chrono::milliseconds(order_timeout_ms);
  options.max_open_episodes = flags.max_open_episodes;  // a start beyond: RESOURCE_EXHAUSTED
  options.idle_timeout = std::chrono::seconds(flags.episode_idle_timeout_s);  // the store keeps it
  log::Init("memory" + (options.num_shards > 1 ? "-" + std::to_string(options.shard) : std::string()) +
                (options.num_replicas > 1 ? "-r" + std::to_string(options.replica) : std::string()),
            flags.log_level);

  auto ckpt = std::make_unique<weights::Checkpoint>();
  if (Status s = weights::OpenCheckpoint(flags.checkpoint, ckpt.get()); !s.ok()) {
    log::Get()->critical("event=startup_failed what=\"{}\"", s.ToString());
    return 1;
  }
  memory::MemoryDims dims;
  std::unique_ptr<memory::MemoryModel> model;
  if (Status s = memory::MemoryDims::FromConfig(ckpt->config, &dims); !s.ok()) {
    log::Get()->critical("event=startup_failed what=\"{}\"", s.ToString());
    return 1;
  }
  if (Status s = memory::MemoryModel::Load(dims, *ckpt->weights, &model); !s.ok()) {
    log::Get()->critical("event=startup_failed what=\"{}\"", s.ToString());
    return 1;
  }
  ::mkdir(data_dir.c_str(), 0755);
  const std::string store_path = data_dir + "/vaults-shard" + std::to_string(options.shard) + "of" +
                                 std::to_string(options.num_shards) +
                                 (options.replica > 0 ? "-replica" + std::to_string(options.replica) : std::string()) +
                                 ".db";
  // Read-only first: a damaged or rolled-back store is copied aside before
  // SQLite, opened for writing, may recover or checkpoint its -wal.
  memory::PrecheckResult pre;
  if (Status s = memory::PrecheckStore(store_path, &pre); !s.ok()) {
    log::Get()->critical("event=startup_failed store={} what=\"{}\"", store_path, s.ToString());
    return 1;
  }
  if (!pre.copy_dir.empty()) {
    log::Get()->error("event=store_damaged store={} damaged_episodes={} copy={}", store_path, pre.damaged.size(),
                      pre.copy_dir);
  }
  std::unique_ptr<memory::VaultStore> store;
  if (Status s = memory::VaultStore::Open(store_path, full_sync, &store); !s.ok()) {
    log::Get()->critical("event=startup_failed store={} what=\"{}\"", store_path, s.ToString());
    return 1;
  }

  try {
    service::Runtime rt({"memory", ckpt->model_id(), flags.TransportOptions("lamem-memory", "memory")});
    TransportOutbox outbox(rt, options.num_replicas > 1);
    std::unique_ptr<memory::MemoryService> svc;
    if (Status s = memory::MemoryService::Create(ckpt->config, std::move(model), std::move(store), options, &outbox,
                                                 &svc);
        !s.ok()) {
      log::Get()->critical("event=startup_failed store={} what=\"{}\"", store_path, s.ToString());
      return 1;
    }
    // Warm up before any subscription exists: the service is not thread-safe.
    if (Status w = svc->Warmup(); !w.ok()) return service::StartupFailed("warm-up: " + w.ToString());
    // Replicas: inputs are buffered until a live peer has handed over its
    // state (set before any subscription exists; the Ticker asks).
    svc->BeginCatchUp();
    service::WorkQueue queue(queue_capacity);
    memory::MemoryService* m = svc.get();
    auto control = service::Subscribe<msg::EpisodeControl>(rt, queue, topics::kEpisodeControl,
                                                           [m](msg::EpisodeControl&& c) { m->OnControl(c); });
    auto encoded = service::Subscribe<msg::EncodedObservation>(
        rt, queue, topics::kEncodedObservation, [m](msg::EncodedObservation&& e) { m->OnEncoded(std::move(e)); });
    auto tokens = service::Subscribe<msg::ActionTokens>(rt, queue, topics::kActionTokens,
                                                        [m](msg::ActionTokens&& a) { m->OnActionTokens(std::move(a)); });
    std::unique_ptr<transport::Reader<msg::MemorySync>> asks, answers;
    if (svc->replicated()) {
      asks = service::Subscribe<msg::MemorySync>(rt, queue, topics::kMemorySyncRequest,
                                                 [m](msg::MemorySync&& r) { m->OnSyncRequest(r); });
      answers = service::Subscribe<msg::MemorySync>(rt, queue, topics::kMemorySync,
                                                    [m](msg::MemorySync&& s) { m->OnSync(std::move(s)); });
    }
    service::Ticker ticker(queue, std::chrono::milliseconds(50), [m, &rt, &queue] {
      m->Tick();
      rt.SetLoad(static_cast<float>(queue.Pending()));
      if (!m->catching_up()) rt.SetReady(true);  // a replica is ready once it has caught up
    });
    log::Get()->info("event=ready store={} shard={}/{} replica={}/{} open_episodes={} quarantined={}", store_path,
                     options.shard, options.num_shards, options.replica, options.num_replicas, svc->open_episodes(),
                     svc->quarantined().size());
    if (!svc->replicated()) rt.SetReady(true);  // a replica: the ticker, once it has caught up
    rt.WaitForShutdown();
    control.reset();
    encoded.reset();
    tokens.reset();
    asks.reset();
    answers.reset();
    queue.Stop();
  } catch (const std::exception& e) {
    log::Get()->critical("event=fatal what=\"{}\"", e.what());
    return 1;
  }
  return 0;
}

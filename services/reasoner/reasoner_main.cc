// lamem-reasoner: EncodedObservation(t) + MemoryTokens(t) -> ActionTokens(t).
//   lamem-reasoner --checkpoint DIR [--join-timeout-ms 3000] [--vendor ...]
#include "common/service/openmp_env.h"
#include "common/model/checkpoint.h"
#include "common/service/cli.h"
#include "common/service/episode_activity.h"
#include "common/service/host.h"
#include "services/reasoner/reasoner_stage.h"
#include "services/reasoner/unacked_writes.h"

namespace {
int64_t NowNs() {
  return std::chrono::duration_cast<std::chrono::nanoseconds>(std::chrono::system_clock::now().time_since_epoch())
      .count();
}
}  // namespace

int main(int argc, char** argv) {
  using namespace lamem;
  service::EnsurePassiveOpenMP(argv);
  CLI::App app{"lamem-reasoner: the memory weaver + LLaMA reasoner as a service"};
  service::CommonFlags flags;
  flags.Add(app, true);
  flags.AddEpisodeBounds(app);
  int join_timeout_ms = 3000;
  app.add_option("--join-timeout-ms", join_timeout_ms, "how long half of a step waits for the other half");
  CLI11_PARSE(app, argc, argv);
  log::Init("reasoner", flags.log_level);

  auto ckpt = std::make_unique<weights::Checkpoint>();
  if (Status s = weights::OpenCheckpoint(flags.checkpoint, ckpt.get()); !s.ok()) return service::StartupFailed(s.ToString());
  try {
    service::Runtime rt({"reasoner", ckpt->model_id(), flags.TransportOptions("lamem-reasoner", "reasoner")});
    auto out = rt.participant().CreateWriter<msg::ActionTokens>(topics::kActionTokens.name, topics::kActionTokens.qos);
    std::unique_ptr<reasoner::ReasonerStage> stage;
    reasoner::UnackedWrites unacked;  // the memory's lost-write recovery (unacked_writes.h)
    Status s = reasoner::ReasonerStage::Create(
        *ckpt, std::chrono::milliseconds(join_timeout_ms),
        [&](const msg::ActionTokens& a) {
          out->Write(a);
          if (stage && stage->uses_memory()) unacked.Sent(a, NowNs());
          rt.CountHandled();
        },
        [&](int64_t e, int32_t t, const Status& st) { rt.ReportError(e, t, st); }, &stage);
    if (!s.ok()) return service::StartupFailed(s.ToString());
    // Warm up before any subscription exists: the stage is not thread-safe.
    if (Status w = stage->Warmup(); !w.ok()) return service::StartupFailed("warm-up: " + w.ToString());
    service::WorkQueue queue;
    service::EpisodeActivity activity(flags.max_open_episodes, std::chrono::seconds(flags.episode_idle_timeout_s));
    auto enc = service::Subscribe<msg::EncodedObservation>(rt, queue, topics::kEncodedObservation,
                                                           [&](msg::EncodedObservation&& e) {
                                                             Status s = activity.Touch(e.episode_id);
                                                             if (!s.ok()) return rt.ReportError(e.episode_id, e.step, s);
                                                             stage->OnEncoded(std::move(e));
                                                           });
    auto mem = service::Subscribe<msg::MemoryTokens>(rt, queue, topics::kMemoryTokens, [&](msg::MemoryTokens&& m) {
      if (Status s = activity.Touch(m.episode_id); !s.ok()) return rt.ReportError(m.episode_id, m.step, s);
      stage->OnMemory(std::move(m));
    });
    auto control = service::Subscribe<msg::EpisodeControl>(rt, queue, topics::kEpisodeControl, [&](msg::EpisodeControl&& c) {
      // After a reset the memory starts the episode over: a write held from before it must not be resent.
      if (c.command == static_cast<uint8_t>(msg::EpisodeCommand::kReset)) unacked.EndEpisode(c.episode_id);
      if (c.command != static_cast<uint8_t>(msg::EpisodeCommand::kEnd)) return;
      stage->EndEpisode(c.episode_id);
      unacked.EndEpisode(c.episode_id);
      activity.Forget(c.episode_id);
    });
    auto vaults = service::Subscribe<msg::VaultState>(rt, queue, topics::kVaultState, [&](msg::VaultState&& v) {
      if (const msg::ActionTokens* again = unacked.OnVaultState(v, NowNs())) {
        log::Event(spdlog::level::warn, again->episode_id, again->step, "write_resent",
                   "memory's VaultState is at step {}", v.last_step);
        out->Write(*again);
      }
    });
    service::Ticker ticker(queue, std::chrono::milliseconds(50), [&] { stage->Tick(); });
    service::Ticker idle(queue, std::chrono::seconds(1), [&] {
      for (int64_t id : activity.Expired()) {  // a robot that vanished without an end
        stage->EndEpisode(id);
        unacked.EndEpisode(id);
        log::Event(spdlog::level::info, id, -1, "episode_idle_freed", "idle_s={}", flags.episode_idle_timeout_s);
      }
    });
    rt.SetReady(true);
    rt.WaitForShutdown();
    enc.reset();
    mem.reset();
    control.reset();
    vaults.reset();
    queue.Stop();
  } catch (const std::exception& e) {
    return service::StartupFailed(e.what());
  }
  return 0;
}

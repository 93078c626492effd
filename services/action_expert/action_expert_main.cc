// lamem-action-expert: ActionTokens -> ActionChunk (DiT, DDIM).
//   lamem-action-expert --checkpoint DIR [--vendor ...]
// Stateless: several instances may run (identical results for one request).
#include "common/service/openmp_env.h"
#include "common/model/checkpoint.h"
#include "common/service/cli.h"
#include "common/service/episode_activity.h"
#include "common/service/host.h"
#include "services/action_expert/action_expert_stage.h"

int main(int argc, char** argv) {
  using namespace lamem;
  service::EnsurePassiveOpenMP(argv);
  CLI::App app{"lamem-action-expert: diffusion action head as a service"};
  service::CommonFlags flags;
  flags.Add(app, true);
  flags.AddEpisodeBounds(app);
  CLI11_PARSE(app, argc, argv);
  log::Init("action_expert", flags.log_level);

  auto ckpt = std::make_unique<weights::Checkpoint>();
  std::unique_ptr<action_expert::ActionExpertStage> stage;
  if (Status s = weights::OpenCheckpoint(flags.checkpoint, ckpt.get()); !s.ok()) return service::StartupFailed(s.ToString());
  if (Status s = action_expert::ActionExpertStage::Create(*ckpt, &stage); !s.ok()) return service::StartupFailed(s.ToString());
  // Warm up before any subscription exists: the stage is not thread-safe.
  if (Status w = stage->Warmup(); !w.ok()) return service::StartupFailed("warm-up: " + w.ToString());
  try {
    service::Runtime rt({"action_expert", ckpt->model_id(), flags.TransportOptions("lamem-action-expert", "action_expert")});
    auto out = rt.participant().CreateWriter<msg::ActionChunk>(topics::kActionChunk.name, topics::kActionChunk.qos);
    service::WorkQueue queue;
    service::EpisodeActivity activity(flags.max_open_episodes, std::chrono::seconds(flags.episode_idle_timeout_s));
    auto in = service::Subscribe<msg::ActionTokens>(rt, queue, topics::kActionTokens, [&](msg::ActionTokens&& a) {
      const bool fresh = !activity.Holds(a.episode_id);
      if (Status s = activity.Touch(a.episode_id); !s.ok()) return rt.ReportError(a.episode_id, a.step, s);
      msg::ActionChunk c;
      if (Status s = stage->Process(a, &c); !s.ok()) {
        if (fresh) activity.Forget(a.episode_id);  // a refused message holds no slot (the stage cached nothing)
        return rt.ReportError(a.episode_id, a.step, s);
      }
      out->Write(c);
      rt.CountHandled();
    });
    auto control = service::Subscribe<msg::EpisodeControl>(rt, queue, topics::kEpisodeControl, [&](msg::EpisodeControl&& c) {
      if (c.command != static_cast<uint8_t>(msg::EpisodeCommand::kEnd)) return;
      stage->EndEpisode(c.episode_id);
      activity.Forget(c.episode_id);
    });
    service::Ticker idle(queue, std::chrono::seconds(1), [&] {
      for (int64_t id : activity.Expired()) {
        stage->EndEpisode(id);
        log::Event(spdlog::level::info, id, -1, "episode_idle_freed", "idle_s={}", flags.episode_idle_timeout_s);
      }
    });
    rt.SetReady(true);
    rt.WaitForShutdown();
    in.reset();
    control.reset();
    queue.Stop();
  } catch (const std::exception& e) {
    return service::StartupFailed(e.what());
  }
  return 0;
}

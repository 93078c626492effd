// lamem-encoder: Observation -> EncodedObservation (X_t, I).
//   lamem-encoder --checkpoint DIR [--vendor fastdds|cyclone] [--domain N]
// Stateless apart from per-episode caches: several instances may run; each
// answers every observation (identical results, so duplicates are harmless).
#include "common/service/openmp_env.h"
#include "common/model/checkpoint.h"
#include "common/service/cli.h"
#include "common/service/episode_activity.h"
#include "common/service/host.h"
#include "services/encoder/encoder_stage.h"

int main(int argc, char** argv) {
  using namespace lamem;
  service::EnsurePassiveOpenMP(argv);
  CLI::App app{"lamem-encoder: vision encoder + instruction tokenizer as a service"};
  service::CommonFlags flags;
  flags.Add(app, true);
  flags.AddEpisodeBounds(app);
  CLI11_PARSE(app, argc, argv);
  log::Init("encoder", flags.log_level);

  auto ckpt = std::make_unique<weights::Checkpoint>();
  std::unique_ptr<encoder::EncoderStage> stage;
  if (Status s = weights::OpenCheckpoint(flags.checkpoint, ckpt.get()); !s.ok()) return service::StartupFailed(s.ToString());
  if (Status s = encoder::EncoderStage::Create(*ckpt, &stage); !s.ok()) return service::StartupFailed(s.ToString());
  // Warm up before any subscription exists: the stage is not thread-safe.
  if (Status w = stage->Warmup(); !w.ok()) return service::StartupFailed("warm-up: " + w.ToString());
  try {
    service::Runtime rt({"encoder", ckpt->model_id(), flags.TransportOptions("lamem-encoder", "encoder")});
    auto out = rt.participant().CreateWriter<msg::EncodedObservation>(topics::kEncodedObservation.name,
                                                                      topics::kEncodedObservation.qos);
    service::WorkQueue queue;
    service::EpisodeActivity activity(flags.max_open_episodes, std::chrono::seconds(flags.episode_idle_timeout_s));
    auto obs = service::Subscribe<msg::Observation>(rt, queue, topics::kObservation, [&](msg::Observation&& o) {
      const bool fresh = !activity.Holds(o.episode_id);
      if (Status s = activity.Touch(o.episode_id); !s.ok()) return rt.ReportError(o.episode_id, o.step, s);
      msg::EncodedObservation e;
      if (Status s = stage->Process(o, &e); !s.ok()) {
        if (fresh) activity.Forget(o.episode_id);  // a refused message holds no slot (the stage cached nothing)
        return rt.ReportError(o.episode_id, o.step, s);
      }
      out->Write(e);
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
    obs.reset();
    control.reset();
    queue.Stop();
  } catch (const std::exception& e) {
    return service::StartupFailed(e.what());
  }
  return 0;
}

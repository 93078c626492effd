// OneToOneMain(): the whole main() of such a service: flags (CommonFlags and
// the episode bounds), logging, the checkpoint, Stage::Create and one warm-up
// forward before any subscription exists, then ServeOneToOne.
//
// ServeOneToOne(): the serving loop of a stage with one input topic and one
// output topic (the encoder: Observation -> EncodedObservation; the action
// expert: ActionTokens -> ActionChunk), after its main() has loaded and warmed
// the stage. Per-episode state is capped (--max-open-episodes: one more is
// answered RESOURCE_EXHAUSTED) and freed at EpisodeControl end or after
// --episode-idle-timeout-s; a refused message holds no slot; every failure is
// a ServiceError for its (episode, step). `service` is also the security
// identity's role (common/service/cli.h). Returns main()'s exit code.
// `Stage` needs Process(const In&, Out*) -> Status and EndEpisode(int64_t);
// it runs on the one worker thread only, so it need not be thread-safe.
#pragma once

#include <chrono>
#include <exception>
#include <memory>
#include <string>

#include "common/log.h"
#include "common/model/checkpoint.h"
#include "common/service/openmp_env.h"
#include "common/service/cli.h"
#include "common/service/episode_activity.h"
#include "common/service/host.h"

namespace lamem::service {

template <class In, class Out, class Stage>
int ServeOneToOne(const CommonFlags& flags, const std::string& service, const std::string& participant_name,
                  const std::string& model_id, Stage& stage, const topics::TopicSpec& in_topic,
                  const topics::TopicSpec& out_topic) {
  try {  // an unknown vendor or refused credentials throw from here on
    Runtime rt({service, model_id, flags.TransportOptions(participant_name, service)});
    auto out = rt.participant().CreateWriter<Out>(out_topic.name, out_topic.qos);
    WorkQueue queue;
    EpisodeActivity activity(flags.max_open_episodes, std::chrono::seconds(flags.episode_idle_timeout_s));
    auto in = Subscribe<In>(rt, queue, in_topic, [&](In&& m) {
      const bool fresh = !activity.Holds(m.episode_id);
      if (Status s = activity.Touch(m.episode_id); !s.ok()) return rt.ReportError(m.episode_id, m.step, s);
      Out o;
      if (Status s = stage.Process(m, &o); !s.ok()) {
        if (fresh) activity.Forget(m.episode_id);  // a refused message holds no slot (the stage cached nothing)
        return rt.ReportError(m.episode_id, m.step, s);
      }
      out->Write(o);
      rt.CountHandled();
    });
    auto control = Subscribe<msg::EpisodeControl>(rt, queue, topics::kEpisodeControl, [&](msg::EpisodeControl&& c) {
      if (c.command != static_cast<uint8_t>(msg::EpisodeCommand::kEnd)) return;
      stage.EndEpisode(c.episode_id);
      activity.Forget(c.episode_id);
    });
    Ticker idle(queue, std::chrono::seconds(1), [&] {
      for (int64_t id : activity.Expired()) {
        stage.EndEpisode(id);
        log::Event(spdlog::level::info, id, -1, "episode_idle_freed", "idle_s={}", flags.episode_idle_timeout_s);
      }
    });
    rt.SetReady(true);
    rt.WaitForShutdown();
    in.reset();
    control.reset();
    queue.Stop();
  } catch (const std::exception& e) {
    return StartupFailed(e.what());
  }
  return 0;
}

template <class Stage, class In, class Out>
int OneToOneMain(int argc, char** argv, const std::string& description, const std::string& service,
                 const std::string& participant_name, const topics::TopicSpec& in_topic,
                 const topics::TopicSpec& out_topic) {
  EnsurePassiveOpenMP(argv);
  CLI::App app{description};
  CommonFlags flags;
  flags.Add(app, true);
  flags.AddEpisodeBounds(app);
  CLI11_PARSE(app, argc, argv);
  log::Init(service, flags.log_level);
  auto ckpt = std::make_unique<weights::Checkpoint>();
  std::unique_ptr<Stage> stage;
  if (Status s = weights::OpenCheckpoint(flags.checkpoint, ckpt.get()); !s.ok()) return StartupFailed(s.ToString());
  if (Status s = Stage::Create(*ckpt, &stage); !s.ok()) return StartupFailed(s.ToString());
  // Warm up before any subscription exists: the stage is not thread-safe.
  if (Status w = stage->Warmup(); !w.ok()) return StartupFailed("warm-up: " + w.ToString());
  return ServeOneToOne<In, Out>(flags, service, participant_name, ckpt->model_id(), *stage, in_topic, out_topic);
}

}  // namespace lamem::service

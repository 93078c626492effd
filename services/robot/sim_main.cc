// lamem-sim: the synthetic robot. Drives episodes of the synthetic tabletop
// through the pipeline (over DDS, or --inprocess through the same stages in
// this process) and reports per-step latency.
//
//   lamem-sim [--episodes 3] [--steps 20] [--seed 1] [--out results.json]
//             [--inprocess --checkpoint DIR] [--vendor ...] [--domain N]
#include <algorithm>
#include <cstdio>
#include <fstream>
#include <numeric>

#include <nlohmann/json.hpp>

#include "common/service/openmp_env.h"
#include "common/service/cli.h"
#include "common/service/host.h"
#include "services/robot/inprocess_policy.h"
#include "services/robot/robot_client.h"

namespace {

using namespace lamem;

double Percentile(std::vector<double> v, double p) {
  if (v.empty()) return 0;
  std::sort(v.begin(), v.end());
  return v[std::min(v.size() - 1, static_cast<size_t>(p * (v.size() - 1) + 0.5))];
}

nlohmann::json ToJson(const robot::EpisodeResult& r) {
  nlohmann::json steps = nlohmann::json::array();
  for (const auto& s : r.steps) {
    const Tensor& a = s.chunk.actions;
    std::vector<float> v(a.f32(), a.f32() + a.NumElements());
    steps.push_back({{"step", s.step}, {"latency_ms", s.latency_ms}, {"retries", s.retries},
                     {"shape", a.shape}, {"representation", s.chunk.representation}, {"actions", v}});
  }
  nlohmann::json errors = nlohmann::json::array();
  for (const auto& e : r.errors) {
    errors.push_back({{"step", e.step}, {"stage", e.stage}, {"code", e.code}, {"message", e.message}});
  }
  return {{"episode_id", r.episode_id}, {"instruction", r.instruction}, {"completed", r.completed},
          {"steps", steps}, {"errors", errors}};
}

}  // namespace

int main(int argc, char** argv) {
  service::EnsurePassiveOpenMP(argv);
  CLI::App app{"lamem-sim: the synthetic robot driving the LaMem-VLA pipeline"};
  service::CommonFlags flags;
  flags.Add(app, false);
  int episodes = 3, steps = 20, wait_s = 120, deadline_ms = 3000, retries = 5, image_size = 112;
  int64_t seed = 1, first_episode = 1;
  std::string out_path, checkpoint;
  bool inprocess = false, open_loop = false;
  int ensemble_chunks = robot::RobotClientConfig{}.ensemble_chunks;
  app.add_option("--episodes", episodes, "episodes to run");
  app.add_option("--steps", steps, "policy queries per episode");
  app.add_option("--seed", seed, "scene and policy seed of the first episode");
  app.add_option("--first-episode", first_episode, "id of the first episode (ids are consecutive)");
  app.add_option("--out", out_path, "write every chunk and error as JSON here");
  app.add_option("--wait-s", wait_s, "seconds to wait for the pipeline to be ready");
  app.add_option("--deadline-ms", deadline_ms, "per-step deadline before a retry");
  app.add_option("--retries", retries, "retries per step");
  app.add_option("--image-size", image_size, "rendered image side in pixels");
  app.add_option("--ensemble-chunks", ensemble_chunks, "chunks the ensemble averages (the newest K)")
      ->check(CLI::Range(1, 64));
  app.add_flag("--open-loop", open_loop, "execute the first 4 actions of each chunk instead of the ensemble");
  app.add_flag("--inprocess", inprocess, "run the four stages in this process (no DDS)");
  app.add_option("--checkpoint", checkpoint, "checkpoint for --inprocess")->envname("LAMEM_CHECKPOINT");
  CLI11_PARSE(app, argc, argv);
  log::Init("sim", flags.log_level);

  robot::RobotClientConfig cfg;
  cfg.image_size = image_size;
  cfg.step_deadline = std::chrono::milliseconds(deadline_ms);
  cfg.max_retries = retries;
  cfg.ensemble = !open_loop;
  cfg.ensemble_chunks = ensemble_chunks;

  std::unique_ptr<transport::Participant> participant;
  std::unique_ptr<robot::RobotClient> client;
  std::unique_ptr<robot::InProcessPolicy> local;
  robot::Policy* policy = nullptr;
  std::string model = "pipeline";
  try {
    if (inprocess) {
      if (Status s = robot::InProcessPolicy::Create(checkpoint, &local); !s.ok()) {
        return service::StartupFailed(s.ToString());
      }
      policy = local.get();
      model = local->model_id() + " (in-process)";
    } else {
      participant = transport::Participant::Create(flags.TransportOptions("lamem-sim", "robot"));
      client = std::make_unique<robot::RobotClient>(*participant, cfg);
      std::printf("waiting for the pipeline (encoder, memory, reasoner, action_expert)...\n");
      std::fflush(stdout);
      if (!client->WaitForPipeline(std::chrono::seconds(wait_s))) {
        auto ready = client->ReadyServices();
        std::string have;
        for (const auto& s : ready) have += s + " ";
        return service::StartupFailed("pipeline not ready after " + std::to_string(wait_s) + " s; ready: " + have);
      }
      policy = client.get();
    }
  } catch (const std::exception& e) {
    return service::StartupFailed(e.what());
  }

  nlohmann::json all = nlohmann::json::array();
  std::vector<double> latencies;
  int failed = 0;
  for (int i = 0; i < episodes; ++i) {
    const int64_t id = first_episode + i;
    robot::EpisodeResult r = robot::RunEpisode(*policy, cfg, id, static_cast<uint64_t>(seed + i), seed + i, steps);
    std::vector<double> lat;
    int total_retries = 0;
    for (const auto& s : r.steps) {
      lat.push_back(s.latency_ms);
      total_retries += s.retries;
    }
    latencies.insert(latencies.end(), lat.begin(), lat.end());
    failed += r.completed ? 0 : 1;
    std::printf("episode %lld  \"%s\"  steps %zu/%d  step latency p50 %.1f ms  p99 %.1f ms  retries %d  errors %zu%s\n",
                static_cast<long long>(id), r.instruction.c_str(), r.steps.size(), steps, Percentile(lat, 0.5),
                Percentile(lat, 0.99), total_retries, r.errors.size(), r.completed ? "" : "  INCOMPLETE");
    for (const auto& e : r.errors) {
      std::printf("    error step %d stage %s code %d: %s\n", e.step, e.stage.c_str(), e.code, e.message.c_str());
    }
    std::fflush(stdout);
    all.push_back(ToJson(r));
  }
  const double mean = latencies.empty() ? 0 : std::accumulate(latencies.begin(), latencies.end(), 0.0) / latencies.size();
  std::printf("model %s: %zu steps, latency p50 %.1f ms, p99 %.1f ms, mean %.1f ms (%.1f steps/s), %d of %d episodes incomplete\n",
              model.c_str(), latencies.size(), Percentile(latencies, 0.5), Percentile(latencies, 0.99), mean,
              mean > 0 ? 1000.0 / mean : 0.0, failed, episodes);
  if (!out_path.empty()) {
    std::ofstream(out_path) << nlohmann::json{{"model", model}, {"episodes", all}}.dump() << "\n";
    std::printf("results: %s\n", out_path.c_str());
  }
  return failed == 0 ? 0 : 3;
}

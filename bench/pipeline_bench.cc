// lamem-bench-pipeline: step latency of the distributed pipeline next to the
// in-process path, measured in one run.
//
// It starts the four services as child processes on one DDS domain, then
// alternates episodes: one through the services (RobotClient over DDS), the
// same episode in this process (InProcessPolicy: the model library, the
// same model parts as the stages), so drift in machine load hits both alike. It prints per-stage
// latency (from the in-process path, where each stage is timed alone),
// end-to-end p50/p99 of both paths, the pipeline's overhead and steps/s.
//
// With --security KEYSTORE a second, secure pipeline runs next to the plain
// one (domain + 1), and episodes alternate between the three paths. With
// --memory-replicas R (R > 1) a pipeline whose memory runs as R replicas
// (domain + 2) does likewise: the cost of replication, side by side.
//
//   lamem-bench-pipeline --checkpoint DIR [--episodes 4] [--steps 20] [--vendor cyclone] [--security KEYSTORE]
//                        [--memory-replicas R]
#include <algorithm>
#include <cstdio>
#include <numeric>

#include <CLI/CLI.hpp>

#include "common/service/openmp_env.h"
#include "common/log.h"
#include "common/subprocess.h"
#include "services/robot/inprocess_policy.h"
#include "services/robot/robot_client.h"

namespace {

using namespace lamem;

double Pct(std::vector<double> v, double p) {
  if (v.empty()) return 0;
  std::sort(v.begin(), v.end());
  return v[std::min(v.size() - 1, static_cast<size_t>(p * (v.size() - 1) + 0.5))];
}

}  // namespace

int main(int argc, char** argv) {
  lamem::service::EnsurePassiveOpenMP(argv);
  CLI::App app{"lamem pipeline benchmark: distributed vs in-process step latency"};
  std::string checkpoint = "checkpoints/tiny-untrained", vendor = "cyclone";
  int episodes = 4, steps = 20, warmup = 3, replicas = 1;
  uint32_t domain = 92;
  app.add_option("--checkpoint", checkpoint, "checkpoint directory");
  app.add_option("--episodes", episodes, "episodes per path");
  app.add_option("--steps", steps, "steps per episode");
  app.add_option("--warmup", warmup, "untimed steps first (JIT, page faults)");
  app.add_option("--vendor", vendor, "DDS vendor of every process");
  app.add_option("--domain", domain, "DDS domain id (the secure pipeline uses the next one)");
  std::string keystore;
  app.add_option("--security", keystore, "also run a secure pipeline (lamem-keys keystore), episodes alternating");
  app.add_option("--memory-replicas", replicas, "also run a pipeline with R memory replicas (domain + 2)")
      ->check(CLI::Range(1, 4));
  CLI11_PARSE(app, argc, argv);
  log::Init("bench", "warn");

  const std::string bin = BinDir();
  const std::string dir = MakeTempDir("lamem-bench-pipeline");
  robot::RobotClientConfig cfg;
  cfg.step_deadline = std::chrono::seconds(30);
  // One pipeline: four services on `dom` (secure with `ks`) and a robot client.
  struct Pipe {
    std::vector<std::unique_ptr<ChildProcess>> services;
    std::unique_ptr<transport::Participant> participant;
    std::unique_ptr<robot::RobotClient> client;
  };
  auto start = [&](uint32_t dom, const std::string& ks, const std::string& name, int memories = 1) {
    auto p = std::make_unique<Pipe>();
    for (std::string s : {"encoder", "memory", "reasoner", "action-expert"}) {
      for (int j = 0; j < (s == "memory" ? memories : 1); ++j) {
        std::vector<std::string> a = {bin + "/lamem-" + s, "--checkpoint", checkpoint, "--vendor", vendor,
                                      "--domain", std::to_string(dom), "--log-level", "warn"};
        if (s == "memory") a.insert(a.end(), {"--data-dir", dir + "/" + name + "-memory"});
        if (s == "memory" && memories > 1) {
          a.insert(a.end(), {"--replica", std::to_string(j) + "/" + std::to_string(memories)});
        }
        if (!ks.empty()) a.insert(a.end(), {"--security", ks});
        p->services.push_back(std::make_unique<ChildProcess>(
            a, dir + "/" + name + "-" + s + std::to_string(j) + ".log",
            std::vector<std::string>{"OMP_WAIT_POLICY=passive"}));
      }
    }
    transport::Options o;
    o.vendor = transport::ParseVendor(vendor);
    o.domain_id = dom;
    if (!ks.empty()) {
      o.security_keystore = ks;
      o.security_identity = "robot";
    }
    p->participant = transport::Participant::Create(o);
    p->client = std::make_unique<robot::RobotClient>(*p->participant, cfg);
    return p;
  };
  auto plain = start(domain, "", "plain");
  std::unique_ptr<Pipe> secure;
  if (!keystore.empty()) secure = start(domain + 1, keystore, "secure");
  std::unique_ptr<Pipe> replicated;
  if (replicas > 1) replicated = start(domain + 2, "", "replicated", replicas);
  for (Pipe* p : {plain.get(), secure.get(), replicated.get()}) {
    if (p && !p->client->WaitForPipeline(std::chrono::seconds(300))) {
      std::fprintf(stderr, "pipeline did not come up; logs in %s\n", dir.c_str());
      return 1;
    }
  }
  robot::RobotClient& client = *plain->client;
  std::unique_ptr<robot::InProcessPolicy> local;
  if (Status s = robot::InProcessPolicy::Create(checkpoint, &local); !s.ok()) {
    std::fprintf(stderr, "%s\n", s.ToString().c_str());
    return 1;
  }
  // Warm both paths (oneDNN primitive creation, first-touch page faults).
  robot::RunEpisode(client, cfg, 9000, 1, 1, warmup);
  if (secure) robot::RunEpisode(*secure->client, cfg, 9000, 1, 1, warmup);
  if (replicated) robot::RunEpisode(*replicated->client, cfg, 9000, 1, 1, warmup);
  robot::RunEpisode(*local, cfg, 9000, 1, 1, warmup);

  std::vector<double> dist, dist_sec, dist_rep, inproc, enc, mread, reas, mwrite, expert;
  for (int e = 0; e < episodes; ++e) {
    const int64_t id = 1 + e;
    auto d = robot::RunEpisode(client, cfg, id, static_cast<uint64_t>(id), id, steps);
    for (const auto& s : d.steps) dist.push_back(s.latency_ms);
    if (secure) {
      auto ds = robot::RunEpisode(*secure->client, cfg, id, static_cast<uint64_t>(id), id, steps);
      for (const auto& s : ds.steps) dist_sec.push_back(s.latency_ms);
      if (!ds.completed) std::fprintf(stderr, "secure episode %lld incomplete\n", static_cast<long long>(id));
    }
    if (replicated) {
      auto dr = robot::RunEpisode(*replicated->client, cfg, id, static_cast<uint64_t>(id), id, steps);
      for (const auto& s : dr.steps) dist_rep.push_back(s.latency_ms);
      if (!dr.completed) std::fprintf(stderr, "replicated episode %lld incomplete\n", static_cast<long long>(id));
    }
    robot::RunEpisode(*local, cfg, id, static_cast<uint64_t>(id), id, steps, nullptr);
    // Per-stage times of the in-process run, one step at a time.
    auto r = robot::RunEpisode(*local, cfg, 1000 + id, static_cast<uint64_t>(id), id, steps, [&](int32_t t) {
      if (t == 0) return;
      const auto& st = local->last_times();
      enc.push_back(st.encoder);
      mread.push_back(st.memory_read);
      reas.push_back(st.reasoner);
      mwrite.push_back(st.memory_write);
      expert.push_back(st.action_expert);
      inproc.push_back(st.total());
    });
    if (!d.completed || !r.completed) std::fprintf(stderr, "episode %lld incomplete\n", static_cast<long long>(id));
  }
  std::printf("checkpoint %s, vendor %s, %d episodes x %d steps per path\n", checkpoint.c_str(), vendor.c_str(),
              episodes, steps);
  std::printf("%-28s %10s %10s\n", "", "p50_ms", "p99_ms");
  auto row = [](const char* n, const std::vector<double>& v) { std::printf("%-28s %10.2f %10.2f\n", n, Pct(v, .5), Pct(v, .99)); };
  row("stage encoder", enc);
  row("stage memory read", mread);
  row("stage reasoner (weaver)", reas);
  row("stage memory write", mwrite);
  row("stage action expert", expert);
  row("in-process step", inproc);
  row("distributed step", dist);
  if (secure) row("distributed step (security)", dist_sec);
  if (replicated) row("distributed step (replicas)", dist_rep);
  const double p50d = Pct(dist, .5), p50i = Pct(inproc, .5);
  auto mean = [](const std::vector<double>& v) { return v.empty() ? 0 : std::accumulate(v.begin(), v.end(), 0.0) / v.size(); };
  const double mean_d = mean(dist);
  std::printf("pipeline overhead (p50): %+.1f%%   distributed %.1f steps/s (mean %.2f ms)\n",
              p50i > 0 ? 100.0 * (p50d - p50i) / p50i : 0.0, mean_d > 0 ? 1000.0 / mean_d : 0.0, mean_d);
  if (secure) {
    const double mean_s = mean(dist_sec);
    std::printf("security cost (p50): %+.1f%%   secure distributed %.1f steps/s (mean %.2f ms)\n",
                p50d > 0 ? 100.0 * (Pct(dist_sec, .5) - p50d) / p50d : 0.0, mean_s > 0 ? 1000.0 / mean_s : 0.0,
                mean_s);
  }
  if (replicated) {
    const double mean_r = mean(dist_rep);
    const double sps_1 = mean_d > 0 ? 1000.0 / mean_d : 0.0, sps_r = mean_r > 0 ? 1000.0 / mean_r : 0.0;
    std::printf("memory replicas: 1 replica %.1f steps/s, %d replicas %.1f steps/s (mean %.2f ms), ratio %.3f\n",
                sps_1, replicas, sps_r, mean_r, sps_1 > 0 ? sps_r / sps_1 : 0.0);
  }
  return 0;
}

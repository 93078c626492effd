// lamem-launch: runs the whole pipeline on this host without containers.
//
// Starts lamem-encoder, N lamem-memory shards (each as R replicas),
// lamem-reasoner and
// lamem-action-expert as supervised child processes (restarted with backoff
// when they die, see launch/supervisor.h), all on one DDS domain, each
// logging to <run-dir>/<service>.log. Then runs the client, streams its
// output, and when it finishes stops every service with SIGTERM and prints
// the summary: latency, where logs and results are, restarts per service.
// The exit code is the client's (1 when the launch itself failed).
//
// The client is lamem-sim (--client sim: the scene robot, per-step latency)
// or lamem-eval (--client tabletop: --episodes episodes of each tabletop
// task on held-out seeds through the launched services, success per task
// with 95% intervals; docs/TABLETOP.md).
//
//   lamem-launch [--checkpoint checkpoints/tiny-tabletop] [--episodes 3 --steps 20 --seed 1]
//                [--client sim|tabletop] [--tasks pick_place,cue]
//                [--memory-shards N] [--memory-replicas R] [--vendor cyclone] [--vendor-of encoder=fastdds ...]
//                [--domain N] [--security KEYSTORE] [--run-dir DIR] [--data-dir DIR] [--bin-dir DIR]
//                [-- <extra lamem-sim args>]
// --security (LAMEM_DDS_SECURITY) passes a lamem-keys keystore to every
// process; each authenticates as its own role's identity.
#include <signal.h>
#include <sys/stat.h>
#include <unistd.h>

#include <atomic>
#include <chrono>
#include <climits>
#include <cstdlib>
#include <cstdio>
#include <ctime>
#include <fstream>
#include <map>
#include <sstream>
#include <thread>

#include <CLI/CLI.hpp>
#include <nlohmann/json.hpp>

#include "common/subprocess.h"
#include "common/domain_lock.h"
#include "common/model/config.h"
#include "tools/launch/supervisor.h"

namespace {

using namespace lamem;

std::atomic<bool> g_stop{false};
void OnSignal(int) { g_stop = true; }

void Say(const std::string& line) {
  std::printf("lamem-launch: %s\n", line.c_str());
  std::fflush(stdout);
}

std::string ExeDir() {
  char buf[PATH_MAX];
  ssize_t n = ::readlink("/proc/self/exe", buf, sizeof(buf) - 1);
  if (n <= 0) return ".";
  std::string p(buf, n);
  return p.substr(0, p.rfind('/'));
}

std::string Absolute(const std::string& p) {
  if (!p.empty() && p[0] == '/') return p;
  char cwd[PATH_MAX];
  return std::string(::getcwd(cwd, sizeof(cwd)) ? cwd : ".") + "/" + p;
}

bool MakeDirs(const std::string& path) {
  for (size_t i = 1; i <= path.size(); ++i) {
    if (i == path.size() || path[i] == '/') {
      std::string prefix = path.substr(0, i);
      struct stat st;
      if (::stat(prefix.c_str(), &st) != 0 && ::mkdir(prefix.c_str(), 0755) != 0) return false;
    }
  }
  return true;
}

std::string Timestamp() {
  std::time_t t = std::time(nullptr);
  char buf[32];
  std::strftime(buf, sizeof(buf), "%Y%m%d-%H%M%S", std::localtime(&t));
  return buf;
}

std::string LastLines(const std::string& path, int n) {
  std::ifstream f(path);
  std::vector<std::string> lines;
  for (std::string l; std::getline(f, l);) lines.push_back(l);
  std::string out;
  for (size_t i = lines.size() > static_cast<size_t>(n) ? lines.size() - n : 0; i < lines.size(); ++i) {
    out += "    " + lines[i] + "\n";
  }
  return out;
}

// Copies what the sim wrote since the last call to our stdout; returns the new offset.
std::streamoff Pump(const std::string& path, std::streamoff from) {
  std::ifstream f(path, std::ios::binary);
  f.seekg(from);
  std::string chunk((std::istreambuf_iterator<char>(f)), std::istreambuf_iterator<char>());
  std::fwrite(chunk.data(), 1, chunk.size(), stdout);
  std::fflush(stdout);
  return from + static_cast<std::streamoff>(chunk.size());
}

// The checkpoint's name and one-line summary (ModelConfig::Summary), or
// what is wrong with its config.json.
std::string CheckpointLine(const std::string& checkpoint, bool* untrained) {
  ModelConfig c;
  if (Status s = LoadConfig(checkpoint + "/config.json", &c); !s.ok()) return s.ToString();
  *untrained = c.note.find("UNTRAINED") != std::string::npos;
  return c.name + (c.Summary().empty() ? "" : ": " + c.Summary());
}

}  // namespace

int main(int argc, char** argv) {
  CLI::App app{"lamem-launch: runs the LaMem-VLA pipeline (four services + lamem-sim or lamem-eval) on this host"};
  std::string checkpoint = "checkpoints/tiny-tabletop", run_dir, data_dir, bin_dir = ExeDir();
  std::string vendor = "cyclone", log_level, client = "sim", tasks, security;
  std::vector<std::string> vendor_of, sim_args;
  int episodes = 3, steps = 20, shards = 1, replicas = 1, domain = -1, grace_s = 10;
  launch::RestartPolicy policy;
  int64_t seed = 1;
  app.add_option("--checkpoint", checkpoint, "checkpoint directory")->envname("LAMEM_CHECKPOINT");
  app.add_option("--episodes", episodes, "lamem-sim episodes");
  app.add_option("--steps", steps, "lamem-sim steps per episode");
  app.add_option("--seed", seed, "lamem-sim seed of the first episode");
  app.add_option("--client", client, "what drives the pipeline: sim (lamem-sim, latency) | tabletop (lamem-eval: "
                                     "--episodes per task, success rates)");
  app.add_option("--tasks", tasks, "tabletop tasks (comma separated; default all)");
  app.add_option("--memory-shards", shards, "memory service processes (--shard i/N)")->check(CLI::Range(1, 8));
  app.add_option("--memory-replicas", replicas, "replicas of each memory shard (--replica j/R): N x R processes")
      ->check(CLI::Range(1, 4));
  app.add_option("--vendor", vendor, "DDS vendor of every process: fastdds | cyclone")->envname("LAMEM_DDS_VENDOR");
  app.add_option("--vendor-of", vendor_of, "per-process vendor, e.g. encoder=fastdds (encoder, memory, reasoner, "
                                           "action-expert, sim)");
  app.add_option("--domain", domain, "DDS domain id for every process (default: a free one in 1-99)")
      ->check(CLI::Range(0, 232));
  app.add_option("--security", security, "DDS Security keystore made by lamem-keys, for every process")
      ->envname("LAMEM_DDS_SECURITY");
  app.add_option("--run-dir", run_dir, "logs, results and (by default) memory data go here (default var/run/<time>)");
  app.add_option("--data-dir", data_dir, "memory service data dir (default <run-dir>/memory)");
  app.add_option("--bin-dir", bin_dir, "where the lamem executables are (default: next to lamem-launch)");
  app.add_option("--log-level", log_level, "services' log level")->envname("LAMEM_LOG_LEVEL");
  app.add_option("--stop-grace-s", grace_s, "seconds services get to exit on SIGTERM before SIGKILL");
  app.add_option("--max-restarts", policy.max_quick_failures,
                 "give up on a service after this many restarts in a row that each lived < 30 s");
  app.add_option("sim_args", sim_args, "after --: extra lamem-sim arguments");
  CLI11_PARSE(app, argc, argv);

  // Vendors per process, validated before anything starts.
  const std::vector<std::string> kProcs = {"encoder", "memory", "reasoner", "action-expert", "sim"};
  std::map<std::string, std::string> vendors;
  for (const auto& p : kProcs) vendors[p] = vendor;
  for (std::string kv : vendor_of) {
    auto eq = kv.find('=');
    std::string proc = kv.substr(0, eq), v = eq == std::string::npos ? "" : kv.substr(eq + 1);
    if (proc == "action_expert") proc = "action-expert";
    if (!vendors.count(proc) || (v != "fastdds" && v != "cyclone")) {
      std::fprintf(stderr, "--vendor-of: expected PROCESS=fastdds|cyclone with PROCESS one of encoder, memory, "
                           "reasoner, action-expert, sim; got '%s'\n", kv.c_str());
      return 2;
    }
    vendors[proc] = v;
  }
  if (vendor != "fastdds" && vendor != "cyclone") {
    std::fprintf(stderr, "--vendor: expected fastdds or cyclone, got '%s'\n", vendor.c_str());
    return 2;
  }
  if (client != "sim" && client != "tabletop") {
    std::fprintf(stderr, "--client: expected sim or tabletop, got '%s'\n", client.c_str());
    return 2;
  }
  const std::string client_exe = client == "sim" ? "lamem-sim" : "lamem-eval";
  for (const std::string exe : {"lamem-encoder", "lamem-memory", "lamem-reasoner", "lamem-action-expert",
                                client_exe.c_str()}) {
    if (::access((bin_dir + "/" + exe).c_str(), X_OK) != 0) {
      std::fprintf(stderr, "lamem-launch: %s/%s is missing or not executable (build it, or pass --bin-dir)\n",
                   bin_dir.c_str(), exe.c_str());
      return 2;
    }
  }
  checkpoint = Absolute(checkpoint);
  if (!security.empty()) {
    security = Absolute(security);
    if (::access((security + "/ca.pem").c_str(), R_OK) != 0) {
      std::fprintf(stderr, "lamem-launch: %s/ca.pem not found: --security must name a keystore (lamem-keys create)\n",
                   security.c_str());
      return 2;
    }
  }
  if (::access((checkpoint + "/config.json").c_str(), R_OK) != 0) {
    std::fprintf(stderr, "lamem-launch: %s/config.json not found: --checkpoint must name a checkpoint directory\n",
                 checkpoint.c_str());
    return 2;
  }
  run_dir = Absolute(run_dir.empty() ? "var/run/" + Timestamp() : run_dir);
  data_dir = Absolute(data_dir.empty() ? run_dir + "/memory" : data_dir);
  if (!MakeDirs(run_dir) || !MakeDirs(data_dir)) {
    std::fprintf(stderr, "lamem-launch: cannot create %s or %s\n", run_dir.c_str(), data_dir.c_str());
    return 2;
  }
  if (domain < 0) {
    std::string error;
    domain = ClaimFreeDomain("/tmp/lamem-domains", 1, 99, &error);
    if (domain < 0) {
      std::fprintf(stderr, "lamem-launch: %s\n", error.c_str());
      return 2;
    }
  }

  // The topology: one process per stage, `shards` x `replicas` memory processes.
  auto common = [&](const std::string& proc) {
    std::vector<std::string> a = {"--vendor", vendors[proc], "--domain", std::to_string(domain)};
    if (!log_level.empty()) a.insert(a.end(), {"--log-level", log_level});
    if (!security.empty()) a.insert(a.end(), {"--security", security});
    return a;
  };
  // Several OpenMP processes share the cores: idle threads that spin would
  // steal them from the busy stage, so they sleep unless the user says otherwise.
  std::vector<std::string> child_env;
  if (!std::getenv("OMP_WAIT_POLICY")) child_env.push_back("OMP_WAIT_POLICY=passive");
  // Every process uses its own role's identity, whatever this shell names.
  child_env.push_back("LAMEM_DDS_IDENTITY=");
  std::vector<launch::ServiceSpec> specs;
  std::vector<std::string> spec_vendor;
  auto add = [&](const std::string& name, const std::string& exe, const std::string& proc,
                 std::vector<std::string> extra) {
    std::vector<std::string> a = {bin_dir + "/" + exe, "--checkpoint", checkpoint};
    auto c = common(proc);
    a.insert(a.end(), c.begin(), c.end());
    a.insert(a.end(), extra.begin(), extra.end());
    specs.push_back({name, a, run_dir + "/" + name + ".log", child_env});
    spec_vendor.push_back(vendors[proc]);
  };
  add("encoder", "lamem-encoder", "encoder", {});
  for (int i = 0; i < shards; ++i) {
    for (int j = 0; j < replicas; ++j) {
      // Replicas share the data dir: each has its own store file (memory_main.cc).
      std::string name = shards == 1 ? "memory" : "memory-" + std::to_string(i);
      if (replicas > 1) name += "-r" + std::to_string(j);
      add(name, "lamem-memory", "memory",
          {"--data-dir", data_dir, "--shard", std::to_string(i) + "/" + std::to_string(shards), "--replica",
           std::to_string(j) + "/" + std::to_string(replicas)});
    }
  }
  add("reasoner", "lamem-reasoner", "reasoner", {});
  add("action-expert", "lamem-action-expert", "action-expert", {});

  std::vector<std::string> sim_argv;
  if (client == "sim") {
    sim_argv = {bin_dir + "/lamem-sim", "--episodes", std::to_string(episodes), "--steps", std::to_string(steps),
                "--seed", std::to_string(seed), "--out", run_dir + "/results.json"};
  } else {
    // One contact sheet per task (its first episode), so a user sees what the robot did.
    sim_argv = {bin_dir + "/lamem-eval", "--policies", "model", "--episodes", std::to_string(episodes),
                "--out", run_dir + "/results.json", "--sheets", run_dir + "/sheets", "--sheet-episodes", "1"};
    if (!tasks.empty()) sim_argv.insert(sim_argv.end(), {"--tasks", tasks});
  }
  auto c = common("sim");
  sim_argv.insert(sim_argv.end(), c.begin(), c.end());
  sim_argv.insert(sim_argv.end(), sim_args.begin(), sim_args.end());
  const std::string sim_log = run_dir + "/" + (client == "sim" ? "sim" : "eval") + ".log";

  struct sigaction sa {};
  sa.sa_handler = OnSignal;
  ::sigaction(SIGINT, &sa, nullptr);
  ::sigaction(SIGTERM, &sa, nullptr);

  Say("run dir " + run_dir + ", DDS domain " + std::to_string(domain) +
      (security.empty() ? ", DDS security off" : ", DDS security keystore " + security));
  bool untrained = false;
  Say("checkpoint " + checkpoint + " (" + CheckpointLine(checkpoint, &untrained) + ")");
  if (untrained) {
    Say("WARNING: the checkpoint's config.json marks it UNTRAINED: the pipeline runs, but its actions are meaningless");
  }

  const auto t0 = std::chrono::steady_clock::now();
  launch::Supervisor sup(specs, policy, Say);
  sup.StartAll();
  for (size_t i = 0; i < specs.size(); ++i) Say("started " + specs[i].name + " (" + spec_vendor[i] + "), log " + specs[i].log_path);

  int sim_status = -1;
  std::string failure;
  {
    ChildProcess sim(sim_argv, sim_log, child_env);
    std::streamoff shown = 0;
    while (sim.Running()) {
      if (g_stop) {
        failure = "interrupted";
        break;
      }
      if (!sup.Poll()) {
        failure = sup.gave_up() + " keeps failing; its log ends with:\n" + LastLines(run_dir + "/" + sup.gave_up() + ".log", 15);
        break;
      }
      shown = Pump(sim_log, shown);
      std::this_thread::sleep_for(std::chrono::milliseconds(100));
    }
    if (!failure.empty()) {
      sim.Signal(SIGTERM);
      if (sim.Wait(std::chrono::seconds(5)) == -1) sim.Kill9();
    }
    sim_status = sim.Wait(std::chrono::seconds(5));
    Pump(sim_log, shown);
  }
  sup.StopAll(std::chrono::seconds(grace_s));
  const double wall_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();

  // Summary, and the same facts as JSON for tools.
  // lamem-sim ends with a "model ..." latency line; lamem-eval with a table
  // whose header starts with "task".
  std::string summary;
  {
    std::ifstream f(sim_log);
    bool table = false;
    for (std::string l; std::getline(f, l);) {
      if (client == "sim" && l.rfind("model ", 0) == 0) summary = l;
      if (client == "tabletop") {
        if (l.rfind("task ", 0) == 0) table = true;
        if (l.rfind("results:", 0) == 0) table = false;
        if (table) summary += (summary.empty() ? "" : "\n            ") + l;
      }
    }
  }
  nlohmann::json report = {{"run_dir", run_dir}, {"domain", domain}, {"checkpoint", checkpoint},
                           {"untrained", untrained}, {"sim_exit_status", sim_status},
                           {"sim_log", sim_log}, {"results", run_dir + "/results.json"},
                           {"sheets", client == "tabletop" ? run_dir + "/sheets" : ""}, {"wall_s", wall_s},
                           {"failure", failure}, {"services", nlohmann::json::array()}};
  std::printf("\n== lamem-launch summary (%.1f s) ==\n", wall_s);
  if (untrained) std::printf("checkpoint: %s (UNTRAINED: actions are meaningless)\n", checkpoint.c_str());
  std::printf("%-11s %s\n", (client + ":").c_str(),
              summary.empty() ? ("(no summary; see " + sim_log + ")").c_str() : summary.c_str());
  std::printf("results:    %s/results.json\n", run_dir.c_str());
  if (client == "tabletop") std::printf("pictures:   %s/sheets/ (one contact sheet per task)\n", run_dir.c_str());
  std::printf("logs:       %s/{", run_dir.c_str());
  for (const auto& s : specs) std::printf("%s,", s.name.c_str());
  std::printf("%s}.log\n", client == "sim" ? "sim" : "eval");
  std::printf("restarts:  ");
  for (const auto& r : sup.Reports()) {
    std::printf(" %s %d", r.name.c_str(), r.restarts);
    report["services"].push_back({{"name", r.name}, {"log", r.log_path}, {"restarts", r.restarts},
                                  {"stop_status", r.stop_status}});
  }
  std::printf("\n");
  for (const auto& r : sup.Reports()) {
    if (r.stop_status != 0) std::printf("note: %s ended with status %d at shutdown (0 = clean SIGTERM exit)\n", r.name.c_str(), r.stop_status);
  }
  std::ofstream(run_dir + "/launch.json") << report.dump(2) << "\n";
  if (!failure.empty()) {
    std::printf("FAILED: %s\n", failure.c_str());
    return g_stop ? 130 : 1;
  }
  std::printf("%s exit status %d\n", client_exe.c_str(), sim_status);
  return sim_status;
}

// lamem-eval: the tabletop benchmark, closed loop. For each policy and task
// it runs N episodes on held-out seeds (seed_base + i; the recorder's
// training seeds start at 0 and stay below 1e9) through RunEpisode and
// reports the success rate with a 95% Wilson interval, as a table and JSON.
//
// Policies (--policies, comma separated, run in that order):
//   expert         the scripted expert from the true state (the ceiling)
//   model          the checkpoint (--checkpoint) through the four services over DDS
//   no-memory      the same checkpoint with memory.use_short/use_long off (the
//                  paper's "w/o dual memory"), derived on the fly; needs --launch
//   expert-replay  every observation goes through the pipeline, the expert's
//                  plan is executed (plumbing check, see expert_policy.h)
// With --launch lamem-eval starts the four services itself (child processes,
// one DDS domain, logs in --run-dir) for each pipeline policy; without it it
// connects to a pipeline already running on --domain (e.g. lamem-launch's).
// --inprocess runs the stages in this process instead (no DDS).
// --handoff scores a pipeline policy's memory decision whatever its grasp:
// the scripted expert drives each episode until the task's decision is ahead
// (cue: the block in the hand), the policy from then on (expert_policy.h).
// Every episode reports the look-alike its fingertip came down on first
// (progress.h: cue's bowls, hidden's cups) as "chosen": right / wrong / none.
//
//   lamem-eval --launch --checkpoint checkpoints/tiny-untrained --policies expert,model,no-memory
//              [--tasks restore,hidden] [--episodes 20] [--seed-base 1000000000] [--open-loop 8]
//              [--out results.json] [--sheets DIR --sheet-episodes 1] [--run-dir DIR]
//
// SIGINT / SIGTERM: the episode in flight finishes, then the results of the
// episodes that finished are written (JSON "interrupted": true, each task's
// counts over the episodes it ran) and lamem-eval exits with status 130; the
// launched services get SIGTERM. A second signal ends it at once.
#include <signal.h>
#include <unistd.h>

#include <chrono>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <map>
#include <sstream>

#include <nlohmann/json.hpp>

#include "common/domain_lock.h"
#include "common/log.h"
#include "common/service/cli.h"
#include "common/subprocess.h"
#include "services/robot/inprocess_policy.h"
#include "services/robot/robot_client.h"
#include "services/tabletop/contact_sheet.h"
#include "services/tabletop/eval_stats.h"
#include "services/tabletop/expert_policy.h"
#include "services/tabletop/memory_free.h"
#include "services/tabletop/progress.h"

namespace {

using namespace lamem;
using namespace lamem::tabletop;

volatile sig_atomic_t g_stop = 0;
void OnStopSignal(int sig) {
  g_stop = 1;
  ::signal(sig, SIG_DFL);  // a second one ends the process at once
}

std::vector<std::string> Split(const std::string& s) {
  std::vector<std::string> out;
  std::stringstream ss(s);
  for (std::string item; std::getline(ss, item, ',');) if (!item.empty()) out.push_back(item);
  return out;
}

// The pipeline a policy runs on: launched services + a client, or in-process.
struct Pipeline {
  std::vector<std::unique_ptr<ChildProcess>> services;
  std::unique_ptr<transport::Participant> participant;
  std::unique_ptr<robot::RobotClient> client;
  std::unique_ptr<robot::InProcessPolicy> local;
  robot::Policy* policy = nullptr;
};

}  // namespace

int main(int argc, char** argv) {
  ::signal(SIGINT, OnStopSignal);
  ::signal(SIGTERM, OnStopSignal);
  CLI::App app{"lamem-eval: the tabletop benchmark through the LaMem-VLA pipeline"};
  service::CommonFlags flags;
  flags.Add(app, false);
  std::string policies_arg = "expert,model", tasks_arg, out_path, sheets, run_dir;
  int episodes = 10, wait_s = 180, deadline_ms = 10000, open_loop = 0, sheet_episodes = 1, image_size = 112;
  int ensemble_chunks = robot::RobotClientConfig{}.ensemble_chunks;
  int64_t seed_base = 1000000000, first_episode = 1;
  bool launch = false, inprocess = false, handoff = false;
  app.add_option("--checkpoint", flags.checkpoint, "checkpoint the services load (--launch, --inprocess)")
      ->envname("LAMEM_CHECKPOINT");
  app.add_option("--policies", policies_arg, "expert, model, no-memory, expert-replay (comma separated)");
  app.add_option("--tasks", tasks_arg, "tasks (comma separated; default all)");
  app.add_option("--episodes", episodes, "episodes per task")->check(CLI::Range(1, 100000));
  app.add_option("--seed-base", seed_base, "seed of each task's first episode (held out: >= 1e9)");
  app.add_option("--first-episode", first_episode, "first episode id");
  app.add_option("--open-loop", open_loop, "execute the first K actions of each chunk (0: CogACT ensemble)");
  app.add_option("--ensemble-chunks", ensemble_chunks, "chunks the ensemble averages (the newest K)")
      ->check(CLI::Range(1, 64));
  app.add_option("--image-size", image_size, "observation size (the checkpoint's image_size)");
  app.add_option("--out", out_path, "JSON results");
  app.add_option("--sheets", sheets, "write contact sheets (PNG) of the first --sheet-episodes episodes here");
  app.add_option("--sheet-episodes", sheet_episodes, "episodes per task and policy with a contact sheet");
  app.add_flag("--launch", launch, "start the four services for each pipeline policy");
  app.add_flag("--inprocess", inprocess, "run the stages in this process (no DDS)");
  app.add_flag("--handoff", handoff, "the expert drives until the memory decision is ahead, the policy from then on");
  app.add_option("--run-dir", run_dir, "services' logs and data (default: a temp dir)");
  app.add_option("--wait-s", wait_s, "seconds to wait for the pipeline");
  app.add_option("--deadline-ms", deadline_ms, "per-query deadline before a retry");
  CLI11_PARSE(app, argc, argv);
  log::Init("eval", flags.log_level.empty() ? "warn" : flags.log_level);

  const auto policies = Split(policies_arg);
  const auto tasks = tasks_arg.empty() ? TaskNames() : Split(tasks_arg);
  for (const auto& p : policies) {
    if (p != "expert" && p != "model" && p != "no-memory" && p != "expert-replay") {
      std::fprintf(stderr, "lamem-eval: unknown policy '%s'\n", p.c_str());
      return 2;
    }
    if (p != "expert" && flags.checkpoint.empty() && (launch || inprocess)) {
      std::fprintf(stderr, "lamem-eval: policy %s needs --checkpoint\n", p.c_str());
      return 2;
    }
    if (handoff && (p == "expert" || p == "expert-replay")) {
      std::fprintf(stderr, "lamem-eval: --handoff hands over to a pipeline policy (model, no-memory), not %s\n",
                   p.c_str());
      return 2;
    }
    if (p == "no-memory" && !launch && !inprocess) {
      std::fprintf(stderr, "lamem-eval: no-memory needs --launch or --inprocess (the services must load it)\n");
      return 2;
    }
  }
  if (run_dir.empty()) run_dir = MakeTempDir("lamem-eval");
  std::filesystem::create_directories(run_dir);
  // --launch gives each pipeline policy a memory service whose vault store
  // lives in <run-dir>/<policy>/memory-data. A store left by an earlier
  // evaluation already holds (ended) episodes 1.. and would answer every
  // colliding episode with "episode has ended": refuse before starting
  // anything, and leave the store as it is.
  if (launch) {
    for (const auto& p : policies) {
      if (p == "expert") continue;
      const std::filesystem::path store = std::filesystem::path(run_dir) / p / "memory-data";
      std::error_code ec;
      if (std::filesystem::exists(store, ec) && !std::filesystem::is_empty(store, ec)) {
        std::fprintf(stderr,
                     "lamem-eval: %s holds the vaults of an earlier evaluation, whose episode ids would collide with "
                     "this one's (from --first-episode %lld); use a new --run-dir or move that one away\n",
                     store.string().c_str(), static_cast<long long>(first_episode));
        return 2;
      }
    }
  }
  if (!sheets.empty()) std::filesystem::create_directories(sheets);
  // --launch without --domain: claim a free id in 1-99 with lamem-launch's
  // flock (common/domain_lock.h), so evaluations, launches and the tests'
  // ids (100-230) never share a domain.
  if (launch && flags.domain == 0) {
    std::string error;
    const int d = ClaimFreeDomain("/tmp/lamem-domains", 1, 99, &error);
    if (d < 0) {
      std::fprintf(stderr, "lamem-eval: %s\n", error.c_str());
      return 2;
    }
    flags.domain = static_cast<uint32_t>(d);
  }

  robot::RobotClientConfig cfg;
  cfg.image_size = image_size;
  cfg.step_deadline = std::chrono::milliseconds(deadline_ms);
  cfg.ensemble = open_loop <= 0;
  cfg.execute_steps = std::max(1, open_loop);
  cfg.ensemble_chunks = ensemble_chunks;

  nlohmann::json results = {{"benchmark", "lamem-tabletop"}, {"seed_base", seed_base}, {"episodes_per_task", episodes},
                            {"image_size", image_size},
                            {"execution", open_loop > 0 ? "open-loop " + std::to_string(open_loop) : "ensemble"},
                            {"ensemble_chunks", ensemble_chunks}, {"handoff", handoff},
                            {"policies", nlohmann::json::object()}};
  std::map<std::string, std::map<std::string, std::string>> table;
  int64_t episode_id = first_episode;
  for (size_t pi = 0; pi < policies.size(); ++pi) {
    const std::string& pname = policies[pi];
    Pipeline pipe;
    std::string ckpt = flags.checkpoint;
    if (pname == "no-memory") {
      ckpt = run_dir + "/checkpoint-no-memory";
      if (Status s = MakeMemoryFreeCheckpoint(flags.checkpoint, ckpt); !s.ok()) {
        std::fprintf(stderr, "lamem-eval: %s\n", s.ToString().c_str());
        return 1;
      }
    }
    if (pname != "expert") {
      try {
        if (inprocess) {
          if (Status s = robot::InProcessPolicy::Create(ckpt, &pipe.local); !s.ok()) {
            std::fprintf(stderr, "lamem-eval: %s\n", s.ToString().c_str());
            return 1;
          }
          pipe.policy = pipe.local.get();
        } else {
          if (launch) {
            const std::string dir = run_dir + "/" + pname;
            std::filesystem::create_directories(dir);
            for (std::string exe : {"lamem-encoder", "lamem-memory", "lamem-reasoner", "lamem-action-expert"}) {
              std::vector<std::string> a = {BinDir() + "/" + exe, "--checkpoint", ckpt, "--vendor", flags.vendor,
                                            "--domain", std::to_string(flags.domain)};
              if (exe == "lamem-memory") a.insert(a.end(), {"--data-dir", dir + "/memory-data"});
              // Each service authenticates as its own role: --identity is the robot's alone.
              if (!flags.security.empty()) a.insert(a.end(), {"--security", flags.security});
              pipe.services.push_back(std::make_unique<ChildProcess>(a, dir + "/" + exe + ".log",
                                                                     std::vector<std::string>{"OMP_WAIT_POLICY=passive", "LAMEM_DDS_IDENTITY="}));
            }
          }
          pipe.participant = transport::Participant::Create(flags.TransportOptions("lamem-eval", "robot"));
          pipe.client = std::make_unique<robot::RobotClient>(*pipe.participant, cfg);
          std::printf("%s: waiting for the pipeline on domain %u (checkpoint %s)...\n", pname.c_str(), flags.domain,
                      ckpt.c_str());
          std::fflush(stdout);
          if (!pipe.client->WaitForPipeline(std::chrono::seconds(wait_s))) {
            std::fprintf(stderr, "lamem-eval: pipeline not ready after %d s (logs in %s)\n", wait_s, run_dir.c_str());
            return 1;
          }
          pipe.policy = pipe.client.get();
        }
      } catch (const std::exception& e) {
        std::fprintf(stderr, "lamem-eval: %s\n", e.what());
        return 1;
      }
    }
    ExpertPolicy expert(16, pname == "expert-replay" || handoff ? pipe.policy : nullptr);
    expert.SetHandoff(handoff);
    robot::Policy* policy = (pname == "expert" || pname == "expert-replay" || handoff) ? &expert : pipe.policy;

    nlohmann::json ptasks = nlohmann::json::object();
    for (const auto& task : tasks) {
      int ok = 0, grasped = 0, graspable = 0, reach_n = 0, chose_right = 0, chose_wrong = 0, handed = 0;
      bool has_decision = false;
      double steps_sum = 0, reach_sum = 0, start_sum = 0;
      nlohmann::json detail = nlohmann::json::array();
      for (int i = 0; i < episodes && !g_stop; ++i) {
        const uint64_t seed = static_cast<uint64_t>(seed_base + i);
        std::unique_ptr<TabletopEnv> env;
        if (Status s = TabletopEnv::Create(task, seed, {}, &env); !s.ok()) {
          std::fprintf(stderr, "lamem-eval: %s\n", s.ToString().c_str());
          return 2;
        }
        expert.Reset(env.get(), seed);
        std::unique_ptr<ContactSheet> sheet;
        World shown;
        robot::EpisodeHooks hooks;
        EpisodeProgress progress;
        progress.Observe(*env);
        if (!sheets.empty() && i < sheet_episodes) {
          sheet = std::make_unique<ContactSheet>(pname + " / " + task + " seed " + std::to_string(seed) + ": " +
                                                 env->Instruction());
          hooks.before_step = [&](int32_t) { shown = env->world(); };
        }
        hooks.after_step = [&](int32_t t, const cv::Mat& rgb, const std::vector<robot::Action>& executed) {
          progress.Observe(*env);
          if (sheet) sheet->Add(t, rgb, shown, executed);
        };
        auto t0 = std::chrono::steady_clock::now();
        robot::EpisodeResult r =
            robot::RunEpisode(*policy, cfg, episode_id++, *env, static_cast<int64_t>(seed), env->task().budget(), hooks);
        const double secs = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
        ok += r.success;
        steps_sum += r.env_steps;
        const char* outcome = env->outcome() == Outcome::kSuccess ? "success"
                              : env->outcome() == Outcome::kFailure ? "failure" : "out of steps";
        nlohmann::json ep = {{"seed", seed}, {"success", r.success}, {"outcome", outcome}, {"env_steps", r.env_steps},
                             {"queries", r.steps.size()}, {"completed", r.completed}, {"errors", r.errors.size()},
                             {"seconds", secs}, {"reach_cm", progress.reach_cm()}, {"start_cm", progress.start_cm()},
                             {"grasped_goal", nullptr}};
        if (progress.goal_object() >= 0) {
          reach_sum += progress.reach_cm();
          start_sum += progress.start_cm();
          ++reach_n;
        }
        if (handoff) {
          ep["handoff_step"] = expert.handoff_step();
          handed += expert.handoff_step() >= 0;
        }
        if (progress.has_decision()) {
          has_decision = true;
          ep["chosen"] = progress.chosen() < 0 ? nlohmann::json(nullptr) : nlohmann::json(progress.chose_right() ? "right" : "wrong");
          chose_right += progress.chose_right();
          chose_wrong += progress.chosen() >= 0 && !progress.chose_right();
        }
        if (progress.graspable_goal()) {
          ep["grasped_goal"] = progress.grasped_goal();
          grasped += progress.grasped_goal();
          ++graspable;
        }
        detail.push_back(std::move(ep));
        if (!r.errors.empty()) {
          std::fprintf(stderr, "  %s/%s seed %llu: %zu errors, first: [%s] %s\n", pname.c_str(), task.c_str(),
                       static_cast<unsigned long long>(seed), r.errors.size(), r.errors[0].stage.c_str(),
                       r.errors[0].message.c_str());
        }
        if (sheet) {
          const std::string path = sheets + "/" + pname + "-" + task + "-" + std::to_string(seed) + ".png";
          sheet->Write(path, std::string(outcome) + " after " + std::to_string(r.env_steps) + " actions");
        }
      }
      const int ran = static_cast<int>(detail.size());  // fewer than --episodes if interrupted
      if (ran == 0) break;
      auto [lo, hi] = Wilson95(ok, ran);
      ptasks[task] = {{"successes", ok}, {"episodes", ran}, {"rate", static_cast<double>(ok) / ran},
                      {"ci95", {lo, hi}}, {"memory_task", MakeTask(task)->needs_memory()},
                      {"mean_env_steps", steps_sum / ran}, {"episodes_detail", detail},
                      // Partial credit (progress.h): the first subgoal's object reached and grasped.
                      {"mean_reach_cm", reach_n ? reach_sum / reach_n : -1.0},
                      {"mean_start_cm", reach_n ? start_sum / reach_n : -1.0},
                      {"grasped_goal", graspable ? nlohmann::json(grasped) : nlohmann::json(nullptr)},
                      {"graspable_episodes", graspable}};
      if (has_decision) ptasks[task]["chosen"] = {{"right", chose_right}, {"wrong", chose_wrong}};
      if (handoff) ptasks[task]["handed_over"] = handed;
      char cell[64];
      std::snprintf(cell, sizeof(cell), "%3d/%-3d %.2f [%.2f,%.2f]", ok, ran, static_cast<double>(ok) / ran, lo, hi);
      table[task][pname] = cell;
      char partial[96] = "";
      if (reach_n) std::snprintf(partial, sizeof(partial), "  (first subgoal: %.1f -> %.1f cm",
                                  start_sum / reach_n, reach_sum / reach_n);
      if (reach_n && graspable) {
        std::snprintf(partial + std::strlen(partial), sizeof(partial) - std::strlen(partial), ", grasped %d/%d)",
                      grasped, graspable);
      } else if (reach_n) {
        std::strncat(partial, ")", sizeof(partial) - std::strlen(partial) - 1);
      }
      char decision[96] = "";
      if (has_decision) std::snprintf(decision, sizeof(decision), "  (chose right %d, wrong %d, none %d)", chose_right,
                                      chose_wrong, ran - chose_right - chose_wrong);
      if (handoff) std::snprintf(decision + std::strlen(decision), sizeof(decision) - std::strlen(decision),
                                 "  (handed over %d/%d)", handed, ran);
      std::printf("  %-14s %-11s %s%s%s\n", pname.c_str(), task.c_str(), cell, partial, decision);
      std::fflush(stdout);
    }
    if (!ptasks.empty()) results["policies"][pname] = {{"checkpoint", pname == "expert" ? "" : ckpt}, {"tasks", ptasks}};
    if (g_stop) break;
  }
  results["interrupted"] = g_stop != 0;
  std::printf("\n%-11s %-7s", "task", "memory");
  for (const auto& p : policies) std::printf(" %-28s", p.c_str());
  std::printf("\n");
  for (const auto& task : tasks) {
    std::printf("%-11s %-7s", task.c_str(), MakeTask(task)->needs_memory() ? "yes" : "no");
    for (const auto& p : policies) std::printf(" %-28s", table[task][p].c_str());
    std::printf("\n");
  }
  if (!out_path.empty()) {
    std::ofstream(out_path) << results.dump(1) << "\n";
    std::printf("results: %s\n", out_path.c_str());
  }
  if (!sheets.empty()) std::printf("contact sheets: %s\n", sheets.c_str());
  if (g_stop) {
    std::fprintf(stderr, "lamem-eval: interrupted; the results hold the episodes that finished\n");
    return 130;
  }
  return 0;
}

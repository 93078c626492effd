// lamem-record: scripted-expert demonstrations for training (docs/DATA.md).
// Writes <out>/demos.lmdemo (all tasks, seeds seed..seed+N-1 per task) and
// <out>/dataset_statistics.json (q01/q99/mask over the executed actions).
// With --policy CHECKPOINT the episodes are on-policy instead (DAgger,
// on_policy.h): the checkpoint drives, in-process, and the expert labels
// every state it visits; --expert-share mixes the expert's plan into the
// executed chunks. Every episode is kept (failures are what it is for), and
// the statistics are still those of the executed actions.
//
// With --settle N an expert episode that succeeds holding an object (hidden)
// goes on N steps after its success (recorder.h RecordExpert): the arm rises
// with what it holds.
//
//   lamem-record --out DIR [--episodes 100] [--seed 0] [--tasks ...] [--raw] [--keep-failures]
//                [--settle 0] [--policy CHECKPOINT [--expert-share 0.0]]
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <sstream>

#include <CLI/CLI.hpp>

#include "services/robot/inprocess_policy.h"
#include "services/tabletop/dataset_stats.h"
#include "services/tabletop/on_policy.h"
#include "services/tabletop/recorder.h"

using namespace lamem::tabletop;

int main(int argc, char** argv) {
  CLI::App app{"lamem-record: expert demonstrations of the tabletop tasks"};
  std::string out, tasks_arg;
  int episodes = 100, image_size = 112;
  uint64_t seed = 0;
  bool raw = false, keep_failures = false;
  app.add_option("--out", out, "output directory")->required();
  app.add_option("--episodes", episodes, "episodes per task");
  app.add_option("--seed", seed, "first seed (training seeds must stay below 1e9, the evaluator's)");
  app.add_option("--tasks", tasks_arg, "tasks (comma separated; default all)");
  app.add_option("--image-size", image_size, "image side");
  app.add_flag("--raw", raw, "store raw RGB8 instead of PNG");
  app.add_flag("--keep-failures", keep_failures, "also keep episodes the expert failed");
  std::string policy_ckpt;
  double expert_share = 0.0;
  app.add_option("--policy", policy_ckpt, "on-policy (DAgger): this checkpoint drives, the expert labels");
  app.add_option("--expert-share", expert_share, "with --policy: probability a query executes the expert's plan")
      ->check(CLI::Range(0.0, 1.0));
  bool handoff = false;
  app.add_flag("--handoff", handoff,
               "with --policy: the expert alone drives until the memory decision is ahead, the share from then on");
  int ensemble_chunks = lamem::robot::RobotClientConfig{}.ensemble_chunks;
  app.add_option("--ensemble-chunks", ensemble_chunks, "with --policy: chunks the ensemble averages")
      ->check(CLI::Range(1, 64));
  int settle = 0;
  app.add_option("--settle", settle, "expert episodes: steps recorded after a success with an object held (the arm rises with it)")
      ->check(CLI::Range(0, 64));
  CLI11_PARSE(app, argc, argv);
  std::vector<std::string> tasks;
  std::stringstream ss(tasks_arg);
  for (std::string t; std::getline(ss, t, ',');) if (!t.empty()) tasks.push_back(t);
  if (tasks.empty()) tasks = TaskNames();
  if (settle > 0 && !policy_ckpt.empty()) {
    std::fprintf(stderr, "lamem-record: --settle applies to expert demonstrations; on-policy episodes end at the outcome\n");
    return 2;
  }
  if (handoff && policy_ckpt.empty()) {
    std::fprintf(stderr, "lamem-record: --handoff hands the episode over to a --policy; none was given\n");
    return 2;
  }
  if (seed + static_cast<uint64_t>(episodes) > 1000000000ull) {
    std::fprintf(stderr, "lamem-record: seeds >= 1e9 are the evaluator's held-out seeds\n");
    return 2;
  }
  std::filesystem::create_directories(out);
  std::unique_ptr<DemoWriter> writer;
  if (auto s = DemoWriter::Open(out + "/demos.lmdemo", !raw, &writer); !s.ok()) {
    std::fprintf(stderr, "lamem-record: %s\n", s.ToString().c_str());
    return 1;
  }
  std::unique_ptr<lamem::robot::InProcessPolicy> model;
  if (!policy_ckpt.empty()) {
    if (auto s = lamem::robot::InProcessPolicy::Create(policy_ckpt, &model); !s.ok()) {
      std::fprintf(stderr, "lamem-record: --policy: %s\n", s.ToString().c_str());
      return 1;
    }
    keep_failures = true;
  }
  std::vector<DemoEpisode> kept;
  int64_t episode_id = 1;
  for (const auto& task : tasks) {
    int ok = 0, model_queries = 0, steps = 0;
    for (int i = 0; i < episodes; ++i) {
      std::unique_ptr<TabletopEnv> env;
      if (auto s = TabletopEnv::Create(task, seed + i, {}, &env); !s.ok()) {
        std::fprintf(stderr, "lamem-record: %s\n", s.ToString().c_str());
        return 2;
      }
      DemoEpisode e;
      if (model) {
        OnPolicyResult r = RecordOnPolicy(*env, *model,
                                          {.episode_id = episode_id++, .expert_seed = seed + i,
                                           .policy_seed = static_cast<int64_t>(seed + i), .image_size = image_size,
                                           .expert_share = expert_share, .handoff = handoff,
                                           .ensemble_chunks = ensemble_chunks});
        if (!r.errors.empty()) {
          std::fprintf(stderr, "lamem-record: %s seed %llu: %s: %s (kept the %zu steps before it)\n", task.c_str(),
                       static_cast<unsigned long long>(seed + i), r.errors.front().stage.c_str(),
                       r.errors.front().message.c_str(), r.episode.steps.size());
        }
        model_queries += r.model_queries;
        e = std::move(r.episode);
        if (e.steps.empty()) continue;
      } else {
        e = RecordExpert(*env, seed + i, image_size, 16, settle);
      }
      ok += e.success;
      steps += static_cast<int>(e.steps.size());
      if (!e.success && !keep_failures) continue;
      if (auto s = writer->Write(e); !s.ok()) {
        std::fprintf(stderr, "lamem-record: %s\n", s.ToString().c_str());
        return 1;
      }
      for (auto& st : e.steps) st.rgb.release();  // statistics need the actions only
      kept.push_back(std::move(e));
    }
    if (model) {
      std::printf("%-11s on-policy success %d/%d, %d steps, %d of them the model's\n", task.c_str(), ok, episodes,
                  steps, model_queries);
    } else {
      std::printf("%-11s expert success %d/%d\n", task.c_str(), ok, episodes);
    }
    std::fflush(stdout);
  }
  if (auto s = writer->Close(); !s.ok()) return 1;
  std::ofstream(out + "/dataset_statistics.json") << DatasetStatistics(kept, "lamem_tabletop").dump(2) << "\n";
  std::printf("%zu episodes -> %s/demos.lmdemo, statistics -> %s/dataset_statistics.json\n", kept.size(), out.c_str(),
              out.c_str());
  return 0;
}

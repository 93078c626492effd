// lamem-record: scripted-expert demonstrations for training (docs/DATA.md).
// Writes <out>/demos.lmdemo (all tasks, seeds seed..seed+N-1 per task) and
// <out>/dataset_statistics.json (q01/q99/mask over the executed actions).
//
//   lamem-record --out DIR [--episodes 100] [--seed 0] [--tasks ...] [--raw] [--keep-failures]
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <sstream>

#include <CLI/CLI.hpp>

#include "services/tabletop/dataset_stats.h"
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
  CLI11_PARSE(app, argc, argv);
  std::vector<std::string> tasks;
  std::stringstream ss(tasks_arg);
  for (std::string t; std::getline(ss, t, ',');) if (!t.empty()) tasks.push_back(t);
  if (tasks.empty()) tasks = TaskNames();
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
  std::vector<DemoEpisode> kept;
  for (const auto& task : tasks) {
    int ok = 0;
    for (int i = 0; i < episodes; ++i) {
      std::unique_ptr<TabletopEnv> env;
      if (auto s = TabletopEnv::Create(task, seed + i, {}, &env); !s.ok()) {
        std::fprintf(stderr, "lamem-record: %s\n", s.ToString().c_str());
        return 2;
      }
      DemoEpisode e = RecordExpert(*env, seed + i, image_size, 16);
      ok += e.success;
      if (!e.success && !keep_failures) continue;
      if (auto s = writer->Write(e); !s.ok()) {
        std::fprintf(stderr, "lamem-record: %s\n", s.ToString().c_str());
        return 1;
      }
      for (auto& st : e.steps) st.rgb.release();  // statistics need the actions only
      kept.push_back(std::move(e));
    }
    std::printf("%-11s expert success %d/%d\n", task.c_str(), ok, episodes);
  }
  if (auto s = writer->Close(); !s.ok()) return 1;
  std::ofstream(out + "/dataset_statistics.json") << DatasetStatistics(kept, "lamem_tabletop").dump(2) << "\n";
  std::printf("%zu episodes -> %s/demos.lmdemo, statistics -> %s/dataset_statistics.json\n", kept.size(), out.c_str(),
              out.c_str());
  return 0;
}

// lamem-bench-tabletop: cost of one environment step at the model's input
// size: rendering (the Observation image) plus kinematics and task logic,
// with the scripted expert choosing the actions (its cost is reported
// separately). Optionally writes every frame of one episode as PNG.
//
//   lamem-bench-tabletop [--size 112] [--episodes 20] [--dump DIR --task hidden --seed 3]
#include <chrono>
#include <cstdio>

#include <CLI/CLI.hpp>
#include <opencv2/imgcodecs.hpp>

#include "services/tabletop/env.h"
#include "services/tabletop/expert.h"
#include "services/tabletop/renderer.h"

using namespace lamem::tabletop;
using Clock = std::chrono::steady_clock;

int main(int argc, char** argv) {
  CLI::App app{"lamem-bench-tabletop: render + kinematics cost per step"};
  int size = 112, episodes = 20;
  std::string dump, dump_task = "hidden";
  uint64_t dump_seed = 1;
  app.add_option("--size", size, "image side in pixels");
  app.add_option("--episodes", episodes, "expert episodes per task");
  app.add_option("--dump", dump, "write the frames of one episode here (PNG)");
  app.add_option("--task", dump_task, "task of the dumped episode");
  app.add_option("--seed", dump_seed, "seed of the dumped episode");
  CLI11_PARSE(app, argc, argv);

  if (!dump.empty()) {
    std::unique_ptr<TabletopEnv> env;
    if (auto s = TabletopEnv::Create(dump_task, dump_seed, {}, &env); !s.ok()) {
      std::fprintf(stderr, "%s\n", s.ToString().c_str());
      return 2;
    }
    Expert expert({.seed = dump_seed});
    std::printf("%s seed %llu: \"%s\"\n", dump_task.c_str(), static_cast<unsigned long long>(dump_seed),
                env->Instruction().c_str());
    for (int t = 0;; ++t) {
      char name[64];
      std::snprintf(name, sizeof(name), "/%s-%03d.png", dump_task.c_str(), t);
      cv::imwrite(dump + name, RenderBgr(env->world(), size));
      if (env->Done()) break;
      env->Apply(expert.Act(*env).data());
    }
    std::printf("%d steps, success %d\n", env->steps(), env->Success() ? 1 : 0);
    return 0;
  }

  std::printf("%-11s %6s %8s %12s %12s %12s\n", "task", "steps", "success", "render_ms", "kinem_ms", "expert_ms");
  double all_r = 0, all_k = 0;
  long all_n = 0;
  for (const auto& task : TaskNames()) {
    double render = 0, kin = 0, exp = 0;
    long n = 0;
    int ok = 0;
    for (int e = 0; e < episodes; ++e) {
      std::unique_ptr<TabletopEnv> env;
      if (auto s = TabletopEnv::Create(task, 1000 + e, {}, &env); !s.ok()) return 2;
      Expert expert({.seed = static_cast<uint64_t>(e)});
      while (!env->Done()) {
        auto t0 = Clock::now();
        cv::Mat img = env->Render(size);
        auto t1 = Clock::now();
        auto a = expert.Act(*env);
        auto t2 = Clock::now();
        env->Apply(a.data());
        auto t3 = Clock::now();
        render += std::chrono::duration<double, std::milli>(t1 - t0).count();
        exp += std::chrono::duration<double, std::milli>(t2 - t1).count();
        kin += std::chrono::duration<double, std::milli>(t3 - t2).count();
        ++n;
      }
      ok += env->Success();
    }
    std::printf("%-11s %6.1f %5d/%-3d %12.4f %12.5f %12.5f\n", task.c_str(), static_cast<double>(n) / episodes, ok,
                episodes, render / n, kin / n, exp / n);
    all_r += render;
    all_k += kin;
    all_n += n;
  }
  std::printf("all tasks: %ld steps at %dx%d: render %.4f ms + kinematics %.5f ms = %.4f ms per step\n", all_n, size,
              size, all_r / all_n, all_k / all_n, (all_r + all_k) / all_n);
  return 0;
}

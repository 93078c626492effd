// lamem-bench-memory: time of one memory step (Read + Write) at a config's
// sizes with random weights (written to a temporary safetensors file).
// Usage: lamem-bench-memory --config configs/base.json [--steps 40] [--instr 20]
// Not a test: prints milliseconds per Read (mean and min) and per Write over
// the last half of the steps (vaults full: steady state).
#include <algorithm>
#include <chrono>
#include <cmath>
#include <tuple>
#include <cstdio>
#include <random>
#include <string>
#include <vector>

#include <unistd.h>

#include <CLI/CLI.hpp>

#include "common/model/config.h"
#include "services/memory/memory_module.h"

using namespace lamem;

namespace {

void Add(std::vector<weights::NamedTensor>* t, const std::string& name, std::vector<int64_t> shape,
         std::mt19937* rng, float scale) {
  size_t n = 1;
  for (int64_t d : shape) n *= static_cast<size_t>(d);
  std::normal_distribution<float> g(0.f, scale);
  weights::NamedTensor nt{name, shape, std::vector<float>(n)};
  for (auto& v : nt.values) v = g(*rng);
  t->push_back(std::move(nt));
}

void AddBlocks(std::vector<weights::NamedTensor>* t, const std::string& p, const memory::MemoryDims& d,
               std::mt19937* rng) {
  const int64_t C = d.hidden, M = d.mlp_hidden();
  const float s = 1.0f / std::sqrt(static_cast<float>(C));
  for (int i = 0; i < d.m.blocks; ++i) {
    const std::string b = p + ".blocks." + std::to_string(i);
    for (const char* n : {".norm1", ".norm2"}) {
      Add(t, b + n + ".weight", {C}, rng, 0.1f);
      Add(t, b + n + ".bias", {C}, rng, 0.1f);
    }
    Add(t, b + ".attn.qkv.weight", {3 * C, C}, rng, s);
    Add(t, b + ".attn.qkv.bias", {3 * C}, rng, 0.02f);
    Add(t, b + ".attn.proj.weight", {C, C}, rng, s);
    Add(t, b + ".attn.proj.bias", {C}, rng, 0.02f);
    Add(t, b + ".mlp.fc1.weight", {M, C}, rng, s);
    Add(t, b + ".mlp.fc1.bias", {M}, rng, 0.02f);
    Add(t, b + ".mlp.fc2.weight", {C, M}, rng, 1.0f / std::sqrt(static_cast<float>(M)));
    Add(t, b + ".mlp.fc2.bias", {C}, rng, 0.02f);
  }
  Add(t, p + ".norm.weight", {C}, rng, 0.1f);
  Add(t, p + ".norm.bias", {C}, rng, 0.1f);
}

}  // namespace

int main(int argc, char** argv) {
  CLI::App app{"memory step benchmark"};
  std::string config_path;
  int steps = 40, n_instr = 20;
  app.add_option("--config", config_path, "model config JSON")->required();
  app.add_option("--steps", steps, "episode length");
  app.add_option("--instr", n_instr, "instruction tokens");
  CLI11_PARSE(app, argc, argv);

  ModelConfig cfg;
  memory::MemoryDims d;
  Status s = LoadConfig(config_path, &cfg);
  if (s.ok()) s = memory::MemoryDims::FromConfig(cfg, &d);
  if (!s.ok()) {
    std::fprintf(stderr, "%s\n", s.ToString().c_str());
    return 1;
  }
  std::mt19937 rng(1);
  std::vector<weights::NamedTensor> t;
  const int64_t C = d.hidden, R = d.reduce_width(), S = d.se_hidden();
  for (auto [name, in, out] : std::vector<std::tuple<std::string, int64_t, int64_t>>{
           {"curator.reduce", C, R}, {"curator.se_fc1", R, S}, {"curator.se_fc2", S, R}, {"curator.expand", R, C}}) {
    Add(&t, name + ".weight", {out, in}, &rng, 1.0f / std::sqrt(static_cast<float>(in)));
    Add(&t, name + ".bias", {out}, &rng, 0.02f);
  }
  Add(&t, "seeker.query_init", {d.m.n_query_slots, C}, &rng, 0.5f);
  AddBlocks(&t, "seeker", d, &rng);
  for (auto [p, n] : std::vector<std::pair<std::string, int>>{{"condenser.short", d.m.n_short_latents},
                                                              {"condenser.long", d.m.n_long_latents}}) {
    Add(&t, p + ".slots", {n, C}, &rng, 0.5f);
    AddBlocks(&t, p, d, &rng);
    Add(&t, p + ".proj.weight", {C, C}, &rng, 1.0f / std::sqrt(static_cast<float>(C)));
    Add(&t, p + ".proj.bias", {C}, &rng, 0.02f);
  }
  const std::string path = "/tmp/lamem_memory_bench_" + std::to_string(::getpid()) + ".safetensors";
  s = weights::WriteSafeTensors(path, t);
  std::unique_ptr<weights::SafeTensors> st;
  if (s.ok()) s = weights::SafeTensors::Open(path, &st);
  std::unique_ptr<memory::MemoryModel> model;
  if (s.ok()) s = memory::MemoryModel::Load(d, *st, &model);
  std::remove(path.c_str());
  if (!s.ok()) {
    std::fprintf(stderr, "%s\n", s.ToString().c_str());
    return 1;
  }
  memory::MemoryModule mem(model.get());
  memory::MemoryReadout r;
  nn::Mat x(d.n_image_tokens, d.hidden), instr(n_instr, d.hidden), h(d.n_action_tokens, d.hidden);
  std::normal_distribution<float> g(0.f, 1.f);
  for (size_t i = 0; i < instr.size(); ++i) instr.data()[i] = g(rng);
  double read_ms = 0, write_ms = 0, read_min = 1e30;
  int counted = 0;
  using Clock = std::chrono::steady_clock;
  for (int step = 0; step < steps; ++step) {
    for (size_t i = 0; i < x.size(); ++i) x.data()[i] = g(rng);
    for (size_t i = 0; i < h.size(); ++i) h.data()[i] = g(rng);
    const auto t0 = Clock::now();
    s = mem.Read(step, x, instr, &r);
    const auto t1 = Clock::now();
    if (s.ok()) s = mem.Write(step, x, h);
    const auto t2 = Clock::now();
    if (!s.ok()) {
      std::fprintf(stderr, "step %d: %s\n", step, s.ToString().c_str());
      return 1;
    }
    if (step >= steps / 2) {
      const double rm = std::chrono::duration<double, std::milli>(t1 - t0).count();
      read_ms += rm;
      read_min = std::min(read_min, rm);
      write_ms += std::chrono::duration<double, std::milli>(t2 - t1).count();
      ++counted;
    }
  }
  std::printf("config %s: C=%d N_i=%d N_s=%d L=%d K=%d K_q=%d blocks=%d, %lld memory params, %s GEMM\n",
              config_path.c_str(), d.hidden, d.n_image_tokens, d.m.n_short_tokens, d.m.capacity, d.m.top_k,
              d.m.n_query_slots, d.m.blocks, memory::MemoryParameterCount(d), nn::GemmBackend());
  // The minimum is the figure to compare on a shared, loaded machine.
  std::printf("steady state over %d steps: Read mean %.2f ms (min %.2f), Write mean %.2f ms\n", counted,
              read_ms / counted, read_min, write_ms / counted);
  return 0;
}

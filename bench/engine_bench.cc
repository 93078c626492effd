// Engine benchmark (not a test): prints per-module latency of the tiny
// checkpoint and of a synthetic-weight `base` model, LLaMA 12x768 prefill
// tokens/s at 300 tokens (fp32 and bf16 weights), and the GEMM rate the
// backend reaches at M=300. Results go in docs/PERFORMANCE.md.
//
//   lamem-bench-engine [--checkpoint checkpoints/tiny-untrained] [--iters 20] [--no-base]
//                      [--units-config configs/tiny-units.json]
#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <string>
#include <vector>

#include <CLI/CLI.hpp>
#include <omp.h>

#include "common/model/config.h"
#include "common/model/memory_consumption.h"
#include "common/nn/gemm.h"
#include "common/nn/safetensors.h"
#include "services/action_expert/action_expert.h"
#include "services/action_expert/prng.h"
#include "services/encoder/encoder.h"
#include "services/reasoner/weaver.h"

namespace lamem {
namespace {

using Clock = std::chrono::steady_clock;
using nn::Mat;

template <class F>
double MedianMs(int iters, F&& f) {
  f();  // warm-up: primitives, first-touch pages
  std::vector<double> t;
  for (int i = 0; i < iters; ++i) {
    auto a = Clock::now();
    f();
    t.push_back(std::chrono::duration<double, std::milli>(Clock::now() - a).count());
  }
  std::sort(t.begin(), t.end());
  return t[t.size() / 2];
}

void FillRandom(Mat* m, uint64_t seed, float scale) {
  action_expert::SplitMix64 g(seed);
  for (size_t i = 0; i < m->size(); ++i) m->data()[i] = static_cast<float>((g.Uniform() * 2 - 1) * scale);
}

// Synthetic weights for every engine tensor of config c (uniform, ~1/sqrt(fan_in)).
class Synth {
 public:
  explicit Synth(uint64_t seed) : g_(seed) {}
  void Add(const std::string& name, std::vector<int64_t> shape, float center = 0.f) {
    size_t n = 1;
    for (auto d : shape) n *= d;
    const int64_t fan_in = shape.size() >= 2 ? static_cast<int64_t>(n / shape[0]) : 1;
    const float a = shape.size() >= 2 ? 1.7f / std::sqrt(static_cast<float>(fan_in)) : 0.02f;
    weights::NamedTensor t{name, shape, std::vector<float>(n)};
    for (auto& v : t.values) v = center + static_cast<float>((g_.Uniform() * 2 - 1) * a);
    out.push_back(std::move(t));
  }
  void Block(const std::string& p, int64_t d, int64_t m, bool affine, bool ls) {
    if (affine) Add(p + ".norm1.weight", {d}, 1.f), Add(p + ".norm1.bias", {d});
    Add(p + ".attn.qkv.weight", {3 * d, d});
    Add(p + ".attn.qkv.bias", {3 * d});
    Add(p + ".attn.proj.weight", {d, d});
    Add(p + ".attn.proj.bias", {d});
    if (affine) Add(p + ".norm2.weight", {d}, 1.f), Add(p + ".norm2.bias", {d});
    Add(p + ".mlp.fc1.weight", {m, d});
    Add(p + ".mlp.fc1.bias", {m});
    Add(p + ".mlp.fc2.weight", {d, m});
    Add(p + ".mlp.fc2.bias", {d});
    if (ls) Add(p + ".ls1.gamma", {d}, 0.5f), Add(p + ".ls2.gamma", {d}, 0.5f);
  }
  void Model(const ModelConfig& c, bool llm_only) {
    const int64_t N = c.NumPatches(), C = c.llm.hidden;
    for (size_t i = 0; !llm_only && i < c.vision.size(); ++i) {
      const auto& v = c.vision[i];
      const std::string p = "vision." + std::to_string(i);
      Add(p + ".patch_embed.proj.weight", {v.width, 3, v.patch, v.patch});
      Add(p + ".patch_embed.proj.bias", {v.width});
      if (v.class_token) Add(p + ".cls_token", {1, 1, v.width});
      if (v.registers) Add(p + ".reg_token", {1, v.registers, v.width});
      Add(p + ".pos_embed", {1, N + (v.class_token ? 1 : 0), v.width});
      for (int j = 0; j < v.depth - 1; ++j) Block(p + ".blocks." + std::to_string(j), v.width, v.mlp, true, v.layerscale);
    }
    const int64_t F = c.VisionFeatureDim();
    if (!llm_only) Add("projector.fc1.weight", {4 * F, F}), Add("projector.fc1.bias", {4 * F});
    Add("projector.fc2.weight", {C, 4 * F}), Add("projector.fc2.bias", {C});
    if (!llm_only) Add("projector.fc3.weight", {C, C}), Add("projector.fc3.bias", {C});
    Add("llm.embed_tokens.weight", {c.llm.vocab, C});
    for (int j = 0; j < c.llm.layers; ++j) {
      const std::string p = "llm.layers." + std::to_string(j);
      Add(p + ".input_layernorm.weight", {C}, 1.f);
      Add(p + ".post_attention_layernorm.weight", {C}, 1.f);
      for (const char* n : {"q_proj", "k_proj", "v_proj", "o_proj"}) Add(p + ".self_attn." + n + ".weight", {C, C});
      Add(p + ".mlp.gate_proj.weight", {c.llm.ffn, C});
      Add(p + ".mlp.up_proj.weight", {c.llm.ffn, C});
      Add(p + ".mlp.down_proj.weight", {C, c.llm.ffn});
    }
    Add("llm.norm.weight", {C}, 1.f);
    if (llm_only) return;
    Add("weaver.b_s", {C}), Add("weaver.b_l", {C}), Add("weaver.action_queries", {c.llm.n_action_queries, C});
    const auto& a = c.action_expert;
    const int64_t H = a.hidden;
    Add("action_expert.x_embedder.linear.weight", {H, a.action_dim}), Add("action_expert.x_embedder.linear.bias", {H});
    Add("action_expert.t_embedder.mlp.0.weight", {H, 256}), Add("action_expert.t_embedder.mlp.0.bias", {H});
    Add("action_expert.t_embedder.mlp.2.weight", {H, H}), Add("action_expert.t_embedder.mlp.2.bias", {H});
    Add("action_expert.z_embedder.linear.weight", {H, C}), Add("action_expert.z_embedder.linear.bias", {H});
    Add("action_expert.z_embedder.uncondition", {c.llm.n_action_queries, C});
    Add("action_expert.positional_embedding", {c.llm.n_action_queries + a.horizon, H});
    for (int j = 0; j < a.depth; ++j) Block("action_expert.blocks." + std::to_string(j), H, 4 * H, false, false);
    Add("action_expert.final_layer.linear.weight", {a.action_dim, H});
    Add("action_expert.final_layer.linear.bias", {a.action_dim});
  }
  std::vector<weights::NamedTensor> out;

 private:
  action_expert::SplitMix64 g_;
};

struct Engine {
  encoder::Encoder enc;
  reasoner::Weaver weaver;
  action_expert::ActionExpert expert;
};

Status LoadEngine(const weights::SafeTensors& st, const ModelConfig& c, const std::string& tok, Engine* e,
                  nn::GemmPrecision p) {
  LAMEM_RETURN_IF_ERROR(e->enc.Load(st, c, tok, p));
  LAMEM_RETURN_IF_ERROR(e->weaver.Load(st, c, p));
  return e->expert.Load(st, c, p);
}

void BenchModel(const char* label, const ModelConfig& c, Engine* e, int iters) {
  std::vector<uint8_t> img(480 * 640 * 3);
  for (size_t i = 0; i < img.size(); ++i) img[i] = static_cast<uint8_t>((i * 2654435761u) >> 24);
  // The memory rows the weaver takes when the vaults are full (ReadRows).
  const auto m = MemoryConsumption::Create(c);
  Mat x_t, prompt, z, actions, ms(m->ReadRows(false).max, c.llm.hidden), ml(m->ReadRows(true).max, c.llm.hidden);
  FillRandom(&ms, 1, 1.f);
  FillRandom(&ml, 2, 1.f);
  std::vector<int> ids;
  const std::string instr = "put the spoon on the towel";
  Status s;
  const double t_img = MedianMs(iters, [&] { s = e->enc.EncodeImage(img.data(), img.size(), 480, 640, &x_t); });
  const double t_tok = MedianMs(iters, [&] { s = e->enc.EncodeInstruction(instr, &ids, &prompt); });
  if (!s.ok()) {
    std::printf("%s: instruction failed: %s\n", label, s.ToString().c_str());
    return;
  }
  const double t_llm = MedianMs(iters, [&] { s = e->weaver.Forward(prompt, x_t, nullptr, &ms, &ml, &z); });
  if (!s.ok()) {
    std::printf("%s: weaver failed: %s\n", label, s.ToString().c_str());
    return;
  }
  const int T = e->weaver.last_sequence_input().rows();
  const double t_act = MedianMs(iters, [&] { s = e->expert.Sample(z, 42, &actions); });
  const double t_act1 = MedianMs(iters, [&] { s = e->expert.Sample(z, 42, &actions, 1.f); });
  std::printf("%-6s encoder.image %7.2f ms | encoder.instruction %6.3f ms | weaver (%d tokens) %7.2f ms | "
              "action_expert DDIM-%d cfg %.1f %7.2f ms (no cfg %7.2f) | step %7.2f ms\n",
              label, t_img, t_tok, T, t_llm, c.action_expert.inference_steps, c.action_expert.cfg_scale, t_act,
              t_act1, t_img + t_tok + t_llm + t_act);
}

// The weaver of `tiny` fed the condensed memory (L_s + L_l tokens) against the
// same weights fed raw retrieved units (WovenRawUnits, weaver_raw: K units of
// N_s + N_a rows, the units config's memory), side by side in one run.
void BenchWeaverRaw(const ModelConfig& tiny, const std::string& units_cfg, const weights::SafeTensors& st,
                    const std::string& tokenizer, int iters) {
  ModelConfig raw;
  Status s = LoadConfig(units_cfg, &raw);
  if (s.ok() && (raw.llm.hidden != tiny.llm.hidden || raw.llm.layers != tiny.llm.layers || MemoryConsumption::Create(raw)->Condenses())) {
    s = Status(ErrorCode::kInvalidArgument, units_cfg + ": not a weaver_raw config with tiny's LLM");
  }
  encoder::Encoder enc;
  reasoner::Weaver condensed, woven;
  if (s.ok()) s = enc.Load(st, tiny, tokenizer, nn::GemmPrecision::kF32);
  if (s.ok()) s = condensed.Load(st, tiny, nn::GemmPrecision::kF32);
  if (s.ok()) s = woven.Load(st, raw, nn::GemmPrecision::kF32);
  if (!s.ok()) {
    std::printf("weaver_raw row: %s\n", s.ToString().c_str());
    return;
  }
  const int C = tiny.llm.hidden;
  std::vector<uint8_t> img(480 * 640 * 3, 128);
  std::vector<int> ids;
  Mat x_t, prompt, z;
  s = enc.EncodeImage(img.data(), img.size(), 480, 640, &x_t);
  if (s.ok()) s = enc.EncodeInstruction("put the spoon on the towel", &ids, &prompt);
  if (!s.ok()) {
    std::printf("weaver_raw row: %s\n", s.ToString().c_str());
    return;
  }
  auto time_it = [&](reasoner::Weaver* w, const ModelConfig& c, int* tokens) {
    const auto m = MemoryConsumption::Create(c);
    Mat ms(m->ReadRows(false).max, C), ml(m->ReadRows(true).max, C);
    FillRandom(&ms, 1, 1.f);
    FillRandom(&ml, 2, 1.f);
    const double t = MedianMs(iters, [&] { s = w->Forward(prompt, x_t, nullptr, &ms, &ml, &z); });
    *tokens = w->last_sequence_input().rows();
    return s.ok() ? t : -1.0;
  };
  int t_c = 0, t_r = 0;
  const double ms_c = time_it(&condensed, tiny, &t_c);
  const double ms_r = time_it(&woven, raw, &t_r);
  if (ms_c < 0 || ms_r < 0) {
    std::printf("weaver_raw row: %s\n", s.ToString().c_str());
    return;
  }
  std::printf("weaver condensed (%d tokens) %7.2f ms | weaver_raw %s (%d tokens) %7.2f ms | ratio %.2fx\n", t_c,
              ms_c, units_cfg.c_str(), t_r, ms_r, ms_r / ms_c);
}

// fp32, and bf16 where this CPU runs it (nn::Bf16GemmSupported: not on an
// AVX2-only CPU with Debian's oneDNN 2.7, where Set would fall back to fp32).
std::vector<nn::GemmPrecision> Precisions() {
  if (nn::Bf16GemmSupported()) return {nn::GemmPrecision::kF32, nn::GemmPrecision::kBF16};
  static bool said = false;
  if (!said) std::printf("bf16 rows skipped: no bf16 GEMM on this CPU (%s)\n", nn::GemmBackend());
  said = true;
  return {nn::GemmPrecision::kF32};
}

void BenchGemm(int iters) {
  for (auto prec : Precisions()) {
    for (int K : {768, 2048, 4096}) {
      const int M = 300, N = K;
      Mat w(N, K), x(M, K), y(M, N);
      FillRandom(&w, 3, 0.05f);
      FillRandom(&x, 4, 1.f);
      nn::DenseWeight dw;
      dw.Set(w, prec);
      const double ms = MedianMs(iters, [&] { dw.Apply(x.data(), M, nullptr, y.data()); });
      std::printf("gemm %s %s M=%d K=%d N=%d: %.1f GFLOP/s\n", nn::GemmBackend(),
                  prec == nn::GemmPrecision::kF32 ? "f32 " : "bf16", M, K, N, 2.0 * M * N * K / (ms * 1e6));
    }
  }
}

void BenchPrefill(const ModelConfig& base, const weights::SafeTensors& st, int iters) {
  for (auto prec : Precisions()) {
    reasoner::Llama llm;
    Status s = llm.Load(st, "llm", base.llm, 512, prec);
    if (!s.ok()) {
      std::printf("prefill: %s\n", s.ToString().c_str());
      return;
    }
    Mat x0(300, base.llm.hidden), x;
    FillRandom(&x0, 5, 1.f);
    const double ms = MedianMs(iters, [&] {
      x = x0;
      s = llm.Forward(&x);
    });
    std::printf("prefill LLaMA %dx%d (heads %d, ffn %d) 300 tokens %s: %.1f ms = %.0f tokens/s\n", base.llm.layers,
                base.llm.hidden, base.llm.heads, base.llm.ffn, prec == nn::GemmPrecision::kF32 ? "fp32" : "bf16", ms,
                300.0 / (ms / 1000.0));
  }
}

int Main(int argc, char** argv) {
  CLI::App app{"lamem engine benchmark"};
  std::string ckpt = "checkpoints/tiny-untrained", base_cfg = "configs/base.json", units_cfg = "configs/tiny-units.json";
  int iters = 20;
  bool no_base = false, prefill_only = false;
  app.add_option("--checkpoint", ckpt, "tiny checkpoint directory");
  app.add_option("--base-config", base_cfg, "config for the synthetic base model");
  app.add_option("--units-config", units_cfg, "weaver_raw config compared with tiny's condensed memory");
  app.add_option("--iters", iters, "timed iterations per measurement (median reported)");
  app.add_flag("--no-base", no_base, "skip the synthetic base model");
  app.add_flag("--prefill-only", prefill_only, "only the LLaMA 12x768 prefill");
  CLI11_PARSE(app, argc, argv);
  std::printf("threads %d, GEMM backend %s\n", omp_get_max_threads(), nn::GemmBackend());
  if (!prefill_only) BenchGemm(iters);
  ModelConfig tiny;
  Status s = LoadConfig(ckpt + "/config.json", &tiny);
  std::unique_ptr<weights::SafeTensors> st;
  if (s.ok()) s = weights::SafeTensors::Open(ckpt + "/model.safetensors", &st);
  if (!s.ok()) {
    std::printf("tiny checkpoint: %s\n", s.ToString().c_str());
    return 1;
  }
  for (auto prec : Precisions()) {
    if (prefill_only) break;
    Engine e;
    s = LoadEngine(*st, tiny, ckpt + "/tokenizer.model", &e, prec);
    if (!s.ok()) {
      std::printf("tiny load: %s\n", s.ToString().c_str());
      return 1;
    }
    BenchModel(prec == nn::GemmPrecision::kF32 ? "tiny" : "tiny16", tiny, &e, iters);
  }
  if (!prefill_only) BenchWeaverRaw(tiny, units_cfg, *st, ckpt + "/tokenizer.model", iters);
  if (no_base) return 0;
  ModelConfig base;
  s = LoadConfig(base_cfg, &base);
  if (!s.ok()) {
    std::printf("base config: %s\n", s.ToString().c_str());
    return 1;
  }
  base.llm.vocab = 1000;  // the embedding table size does not affect latency
  Synth syn(7);
  syn.Model(base, prefill_only);
  const std::string path = "/tmp/lamem-bench-base.safetensors";
  s = weights::WriteSafeTensors(path, syn.out, weights::StDType::kBF16);
  syn.out.clear();
  std::unique_ptr<weights::SafeTensors> bst;
  if (s.ok()) s = weights::SafeTensors::Open(path, &bst);
  if (!s.ok()) {
    std::printf("base weights: %s\n", s.ToString().c_str());
    return 1;
  }
  BenchPrefill(base, *bst, std::max(3, iters / 4));
  if (prefill_only) {
    std::remove(path.c_str());
    return 0;
  }
  for (auto prec : Precisions()) {
    Engine e;
    s = LoadEngine(*bst, base, ckpt + "/tokenizer.model", &e, prec);
    if (!s.ok()) {
      std::printf("base load: %s\n", s.ToString().c_str());
      return 1;
    }
    BenchModel(prec == nn::GemmPrecision::kF32 ? "base" : "base16", base, &e, std::max(3, iters / 4));
  }
  std::remove(path.c_str());
  return 0;
}

}  // namespace
}  // namespace lamem

int main(int argc, char** argv) { return lamem::Main(argc, argv); }

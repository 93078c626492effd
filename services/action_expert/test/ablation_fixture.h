// Test helper: the Table-4 ablations' fixtures (tests/fixtures/ablation/,
// written by training/fixtures/make_ablation_fixtures.py) on top of the engine
// fixture. Load(mode) builds a checkpoint directory in a temp folder: the
// engine fixture's config with memory.consumer = mode, its model plus the
// mode's policy_memory.* weights, tokenizer and statistics; so the stage
// classes (ActionExpertStage, ReasonerStage) can open it like a real export.
// LoadGated(gate_scale) does the same for weaver_gated.safetensors
// (memory.gate tanh, consumer weaver): its memory gates, times gate_scale
// (0: closed gates), join the model.
// Not thread-safe.
#pragma once

#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <memory>
#include <string>
#include <unistd.h>

#include <nlohmann/json.hpp>

#include "common/model/config.h"
#include "common/model/checkpoint.h"
#include "common/nn/safetensors.h"
#include "services/action_expert/test/fixture.h"

namespace lamem::testing {

inline std::string AblationFixtureDir() {
  const char* src = std::getenv("LAMEM_SOURCE_DIR");
  return std::string(src ? src : ".") + "/tests/fixtures/ablation";
}

struct AblationFixture {
  EngineFixture engine;
  ModelConfig cfg;                               // engine config + memory.consumer
  std::unique_ptr<weights::SafeTensors> golden;  // <mode>.safetensors
  weights::Checkpoint ckpt;                      // the temp checkpoint directory, opened
  nlohmann::json cases;                          // {case: [short rows, long rows]}
  uint64_t sample_seed = 0;
  long long tiny_parameters = 0;

  void Load(MemoryConsumer mode) { Load(mode, MemoryConsumerName(mode), false, 1.0f); }
  void LoadGated(float gate_scale) { Load(MemoryConsumer::kWeaver, "weaver_gated", true, gate_scale); }

  void Load(MemoryConsumer mode, const std::string& name, bool gated, float gate_scale) {
    engine.Load();
    if (::testing::Test::HasFatalFailure()) return;
    Status s = weights::SafeTensors::Open(AblationFixtureDir() + "/" + name + ".safetensors", &golden);
    ASSERT_TRUE(s.ok()) << s.ToString();
    cases = nlohmann::json::parse(golden->metadata().at("cases"));
    sample_seed = std::stoull(golden->metadata().at("sample_seed"));
    tiny_parameters = std::stoll(golden->metadata().at("tiny_parameters"));
    cfg = engine.cfg;
    cfg.memory.consumer = mode;
    cfg.memory.gated = gated;
    namespace fs = std::filesystem;
    const fs::path dir = fs::path(::testing::TempDir()) / ("lamem-ablation-" + name + "-" + std::to_string(getpid()));
    fs::create_directories(dir);
    std::vector<weights::NamedTensor> ts;
    auto add = [&](const weights::SafeTensors& st, const std::string& n) {
      const auto* e = st.Find(n);
      weights::NamedTensor t{n, e->shape, std::vector<float>(e->NumElements())};
      ASSERT_TRUE(st.ReadF32(n, e->shape, t.values.data()).ok()) << n;
      ts.push_back(std::move(t));
    };
    for (const auto& n : engine.model->Names()) add(*engine.model, n);
    for (const auto& n : golden->Names()) {
      const bool gate = n.size() > 12 && n.compare(n.size() - 12, 12, ".memory_gate") == 0;
      if (n.rfind("policy_memory.", 0) == 0 || gate) add(*golden, n);
      if (gate)
        for (float& v : ts.back().values) v *= gate_scale;
    }
    ASSERT_TRUE(weights::WriteSafeTensors((dir / "model.safetensors").string(), ts).ok());
    std::ofstream(dir / "config.json") << ConfigToJson(cfg) << "\n";
    for (const char* f : {"tokenizer.model", "dataset_statistics.json"})
      fs::copy_file(fs::path(FixtureDir()) / f, dir / f, fs::copy_options::overwrite_existing);
    s = weights::OpenCheckpoint(dir.string(), &ckpt);
    ASSERT_TRUE(s.ok()) << s.ToString();
    ASSERT_EQ(ckpt.config.memory.consumer, mode);
  }
  ~AblationFixture() {
    std::error_code ec;
    if (!ckpt.dir.empty()) std::filesystem::remove_all(ckpt.dir, ec);
  }

  nn::Mat Gold(const std::string& n) const {
    nn::Mat m;
    const auto* e = golden->Find(n);
    EXPECT_NE(e, nullptr) << n;
    if (e) EXPECT_TRUE(golden->ReadMat(n, e->shape, &m).ok()) << n;
    return m;
  }
  // The case's memory rows ("short" / "long"), [0 x C] when it has none.
  nn::Mat Rows(const std::string& c, const char* which) const {
    const int n = cases.at(c).at(std::string(which) == "short" ? 0 : 1).get<int>();
    if (n == 0) return nn::Mat(0, cfg.llm.hidden);
    return Gold(c + "." + which);
  }
};

}  // namespace lamem::testing

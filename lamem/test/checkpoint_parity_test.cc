// The committed default checkpoint against the PyTorch reference: the
// first frames of one recorded episode (tests/fixtures/checkpoint_parity/,
// written by training/fixtures/make_checkpoint_parity.py from the same checkpoint),
// each step through the model library (lamem/model.h) in order (encoder
// with the robot's state, memory read, weaver, DDIM with the step's seed,
// un-normalisation, memory write). Every action within 1e-3 of the reference's (F16
// weights; the engine computes in F32). A checkpoint changed without
// regenerating the fixture fails here, by its model id first.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <fstream>
#include <iterator>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "lamem/model.h"

namespace lamem {
namespace {

std::string Source() {
  const char* s = std::getenv("LAMEM_SOURCE_DIR");
  return s ? s : ".";
}

std::vector<uint8_t> ReadBytes(const std::string& path) {
  std::ifstream f(path, std::ios::binary);
  return {std::istreambuf_iterator<char>(f), std::istreambuf_iterator<char>()};
}

TEST(CheckpointParity, DefaultCheckpointMatchesTheReference) {
  const std::string dir = Source() + "/tests/fixtures/checkpoint_parity";
  std::ifstream f(dir + "/expected.json");
  ASSERT_TRUE(f.good()) << dir << "/expected.json is missing";
  const nlohmann::json want = nlohmann::json::parse(f);
  const std::string where = want.at("checkpoint");
  const std::string ckpt = where.rfind('/', 0) == 0 ? where : Source() + "/" + where;

  std::unique_ptr<Model> model;
  Status s = Model::Load(ckpt, &model);
  ASSERT_TRUE(s.ok()) << s.ToString();
  ASSERT_EQ(model->id(), want.at("model_id").get<std::string>())
      << "the checkpoint changed: regenerate the fixture (training/fixtures/make_checkpoint_parity.py)";

  std::unique_ptr<Episode> episode;
  ASSERT_TRUE(model->OpenEpisode(7, &episode).ok());
  const std::string instruction = want.at("instruction");
  double worst = 0;
  int compared = 0;
  for (const auto& fr : want.at("frames")) {
    const int step = fr.at("step");
    ASSERT_EQ(step, episode->steps()) << "the fixture's frames are one episode's steps in order";
    char name[32];
    std::snprintf(name, sizeof name, "/frame_%02d.png", step);
    Observation obs;
    obs.format = Observation::Format::kPng;
    obs.image = ReadBytes(dir + name);
    ASSERT_FALSE(obs.image.empty()) << name;
    obs.instruction = instruction;
    obs.state = fr.at("state").get<std::vector<float>>();
    ActionChunk got;
    s = episode->Step(obs, fr.at("seed").get<int64_t>(), &got);
    ASSERT_TRUE(s.ok()) << "step " << step << ": " << s.ToString();
    const auto& chunk = fr.at("chunk");
    ASSERT_EQ(static_cast<size_t>(got.horizon), chunk.size());
    for (size_t r = 0; r < chunk.size(); ++r) {
      ASSERT_EQ(static_cast<size_t>(got.dim), chunk[r].size());
      for (size_t c = 0; c < chunk[r].size(); ++c) {
        const double d = std::fabs(got.at(r, c) - chunk[r][c].get<double>());
        worst = std::max(worst, d);
        EXPECT_LE(d, 1e-3) << "step " << step << " row " << r << " dim " << c;
        ++compared;
      }
    }
  }
  EXPECT_GE(want.at("frames").size(), 20u);
  std::printf("checkpoint parity: %d actions over %zu frames, max |C++ - PyTorch| = %.2e\n", compared,
              want.at("frames").size(), worst);
}

}  // namespace
}  // namespace lamem

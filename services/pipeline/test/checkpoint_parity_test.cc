// The committed default checkpoint against the PyTorch reference: the
// first frames of one recorded episode (tests/fixtures/checkpoint_parity/,
// written by training/fixtures/make_checkpoint_parity.py from the same checkpoint),
// each step through the in-process pipeline in order (encoder with the
// robot's state, memory read, weaver, memory write, DDIM with the step's
// seed, un-normalisation). Every action within 1e-3 of the reference's (F16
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

#include "services/pipeline/inprocess_policy.h"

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

  std::unique_ptr<pipeline::InProcessPolicy> policy;
  Status s = pipeline::InProcessPolicy::Create(ckpt, ":memory:", &policy);
  ASSERT_TRUE(s.ok()) << s.ToString();
  ASSERT_EQ(policy->model_id(), want.at("model_id").get<std::string>())
      << "the checkpoint changed: regenerate the fixture (training/fixtures/make_checkpoint_parity.py)";

  const int64_t episode = 7;
  const std::string instruction = want.at("instruction");
  policy->SendControl(episode, msg::EpisodeCommand::kStart, 0, instruction);
  double worst = 0;
  int compared = 0;
  for (const auto& fr : want.at("frames")) {
    const int step = fr.at("step");
    char name[32];
    std::snprintf(name, sizeof name, "/frame_%02d.png", step);
    msg::Observation obs;
    obs.episode_id = episode;
    obs.step = step;
    obs.seed = fr.at("seed");
    obs.instruction = instruction;
    obs.image_format = static_cast<uint8_t>(msg::ImageFormat::kPng);
    obs.image = ReadBytes(dir + name);
    ASSERT_FALSE(obs.image.empty()) << name;
    obs.state = fr.at("state").get<std::vector<float>>();
    robot::StepRecord rec;
    std::vector<msg::ServiceError> errors;
    ASSERT_TRUE(policy->Query(obs, &rec, &errors))
        << "step " << step << ": " << (errors.empty() ? "no chunk" : errors[0].message);
    const auto& chunk = fr.at("chunk");
    const Tensor& a = rec.chunk.actions;
    ASSERT_EQ(a.shape.size(), 2u);
    ASSERT_EQ(a.shape[0], chunk.size());
    const float* got = reinterpret_cast<const float*>(a.data.data());
    for (size_t r = 0; r < chunk.size(); ++r) {
      ASSERT_EQ(a.shape[1], chunk[r].size());
      for (size_t c = 0; c < chunk[r].size(); ++c) {
        const double d = std::fabs(got[r * a.shape[1] + c] - chunk[r][c].get<double>());
        worst = std::max(worst, d);
        EXPECT_LE(d, 1e-3) << "step " << step << " row " << r << " dim " << c;
        ++compared;
      }
    }
  }
  policy->SendControl(episode, msg::EpisodeCommand::kEnd, 0, instruction);
  EXPECT_GE(want.at("frames").size(), 20u);
  std::printf("checkpoint parity: %d actions over %zu frames, max |C++ - PyTorch| = %.2e\n", compared,
              want.at("frames").size(), worst);
}

}  // namespace
}  // namespace lamem

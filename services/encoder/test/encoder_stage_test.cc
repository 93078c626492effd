// EncoderStage and the state token (state_projector.h): a checkpoint that
// declares a state turns Observation.state into s_t = W (q - mean) / std + b
// [1 x C], refuses a state of the wrong size naming observation.state; one
// without a state sends [0 x C] and ignores whatever the robot reports. Load
// errors (missing projector or statistics, a projector nobody declared,
// std <= 0) name what is wrong. Checkpoints are the engine fixture
// (tests/fixtures/engine/) rewritten into a temp directory.
#include <gtest/gtest.h>

#include <unistd.h>

#include <filesystem>
#include <fstream>
#include <sstream>

#include <nlohmann/json.hpp>

#include "common/service/tensor_mat.h"
#include "common/model/checkpoint.h"
#include "services/action_expert/test/fixture.h"
#include "services/encoder/encoder_stage.h"

namespace lamem::encoder {
namespace {

namespace fs = std::filesystem;

const std::vector<std::string> kNames = {"ee_x", "ee_y", "ee_z", "gripper_width"};

std::string ReadText(const fs::path& p) {
  std::ifstream f(p);
  std::stringstream ss;
  ss << f.rdbuf();
  return ss.str();
}

// A checkpoint directory built from the engine fixture: its config (with the
// state section when `declare_state`), its weights (plus state_projector.*
// when `projector`) and its dataset statistics with `state_stats` (null: none)
// under the one dataset key.
class StateCheckpoints : public ::testing::Test {
 protected:
  void SetUp() override {
    fx_.Load();
    if (HasFatalFailure()) return;
    root_ = fs::path(::testing::TempDir()) / ("lamem-encoder-stage-" + std::to_string(getpid()));
    fs::create_directories(root_);
  }
  void TearDown() override {
    std::error_code ec;
    fs::remove_all(root_, ec);
  }

  std::string Make(const std::string& name, bool declare_state, bool projector, const nlohmann::json& state_stats) {
    const fs::path dir = root_ / name;
    fs::create_directories(dir);
    ModelConfig c = fx_.cfg;
    if (declare_state) {
      c.state.names = kNames;
      c.state.units = {"m", "m", "m", "m"};
    }
    std::ofstream(dir / "config.json") << ConfigToJson(c) << "\n";
    std::vector<weights::NamedTensor> ts;
    for (const auto& n : fx_.model->Names()) {
      const auto* e = fx_.model->Find(n);
      weights::NamedTensor t{n, e->shape, std::vector<float>(e->NumElements())};
      EXPECT_TRUE(fx_.model->ReadF32(n, e->shape, t.values.data()).ok()) << n;
      ts.push_back(std::move(t));
    }
    if (projector) {
      const int C = fx_.cfg.llm.hidden, S = static_cast<int>(kNames.size());
      weights::NamedTensor w{"state_projector.weight", {C, S}, std::vector<float>(static_cast<size_t>(C) * S)};
      weights::NamedTensor b{"state_projector.bias", {C}, std::vector<float>(static_cast<size_t>(C))};
      for (int r = 0; r < C; ++r) {
        for (int k = 0; k < S; ++k) w.values[static_cast<size_t>(r) * S + k] = 0.125f * static_cast<float>((r * 7 + k * 3) % 11 - 5);
        b.values[static_cast<size_t>(r)] = 0.0625f * static_cast<float>(r % 13 - 6);
      }
      ts.push_back(std::move(w));
      ts.push_back(std::move(b));
    }
    EXPECT_TRUE(weights::WriteSafeTensors((dir / "model.safetensors").string(), ts).ok());
    fs::copy_file(fs::path(testing::FixtureDir()) / "tokenizer.model", dir / "tokenizer.model");
    auto stats = nlohmann::json::parse(ReadText(fs::path(testing::FixtureDir()) / "dataset_statistics.json"));
    if (!state_stats.is_null()) stats.begin().value()["state"] = state_stats;
    std::ofstream(dir / "dataset_statistics.json") << stats.dump(2) << "\n";
    return dir.string();
  }

  // Opens dir and creates its stage; the Status of either step.
  Status Create(const std::string& dir, weights::Checkpoint* ckpt, std::unique_ptr<EncoderStage>* stage) {
    LAMEM_RETURN_IF_ERROR(weights::OpenCheckpoint(dir, ckpt));
    return EncoderStage::Create(*ckpt, stage);
  }

  msg::Observation Obs(int32_t step, std::vector<float> state) const {
    msg::Observation o;
    o.episode_id = 7;
    o.step = step;
    o.instruction = "pick up the red block";
    o.width = o.height = static_cast<uint32_t>(fx_.cfg.image_size);
    o.image.resize(static_cast<size_t>(o.width) * o.height * 3);
    for (size_t i = 0; i < o.image.size(); ++i) o.image[i] = static_cast<uint8_t>((i * 37) % 251);
    o.state = std::move(state);
    return o;
  }

  const nlohmann::json kStats = {{"mean", {0.01, -0.12, 0.2, 0.04}}, {"std", {0.1, 0.08, 0.05, 0.02}}};
  testing::EngineFixture fx_;
  fs::path root_;
};

TEST_F(StateCheckpoints, DeclaredStateBecomesOneToken) {
  weights::Checkpoint ckpt;
  std::unique_ptr<EncoderStage> stage;
  Status s = Create(Make("state", true, true, kStats), &ckpt, &stage);
  ASSERT_TRUE(s.ok()) << s.ToString();
  const std::vector<float> q = {0.03f, -0.15f, 0.12f, 0.056f};
  msg::EncodedObservation e;
  s = stage->Process(Obs(0, q), &e);
  ASSERT_TRUE(s.ok()) << s.ToString();
  const int C = fx_.cfg.llm.hidden, S = 4;
  ASSERT_EQ(e.state_tokens.shape, (std::vector<uint32_t>{1, static_cast<uint32_t>(C)}));
  ASSERT_EQ(e.state_tokens.dtype, DType::kF32);
  // s_t = W q_norm + b by hand, from the weights as stored.
  std::vector<float> w(static_cast<size_t>(C) * S), b(static_cast<size_t>(C));
  ASSERT_TRUE(ckpt.weights->ReadF32("state_projector.weight", {C, S}, w.data()).ok());
  ASSERT_TRUE(ckpt.weights->ReadF32("state_projector.bias", {C}, b.data()).ok());
  const auto mean = kStats["mean"].get<std::vector<float>>(), sd = kStats["std"].get<std::vector<float>>();
  for (int r = 0; r < C; ++r) {
    double want = b[static_cast<size_t>(r)];
    for (int k = 0; k < S; ++k) want += w[static_cast<size_t>(r) * S + k] * ((q[k] - mean[k]) / sd[k]);
    EXPECT_NEAR(e.state_tokens.f32()[r], want, 1e-4) << "row 0 col " << r;
  }
  // Another state, another token; X_t and I do not depend on it.
  msg::EncodedObservation e2;
  ASSERT_TRUE(stage->Process(Obs(1, {0.f, 0.f, 0.3f, 0.024f}), &e2).ok());
  EXPECT_FALSE(e2.state_tokens == e.state_tokens);
  EXPECT_TRUE(e2.visual_tokens == e.visual_tokens);
  EXPECT_TRUE(e2.instruction_tokens == e.instruction_tokens);
  EXPECT_TRUE(stage->Warmup().ok());
}

TEST_F(StateCheckpoints, WrongStateSizeIsRefusedNamingTheField) {
  weights::Checkpoint ckpt;
  std::unique_ptr<EncoderStage> stage;
  Status s = Create(Make("state", true, true, kStats), &ckpt, &stage);
  ASSERT_TRUE(s.ok()) << s.ToString();
  int32_t step = 0;
  for (const std::vector<float>& q : {std::vector<float>{}, std::vector<float>{0.1f, 0.2f, 0.3f},
                                      std::vector<float>{0.1f, 0.2f, 0.3f, 0.4f, 0.5f}}) {
    msg::EncodedObservation e;
    s = stage->Process(Obs(step++, q), &e);
    EXPECT_EQ(s.code(), ErrorCode::kInvalidArgument) << q.size();
    EXPECT_NE(s.message().find("observation.state"), std::string::npos) << s.message();
    EXPECT_NE(s.message().find("reads 4 values"), std::string::npos) << s.message();
    EXPECT_NE(s.message().find("got " + std::to_string(q.size())), std::string::npos) << s.message();
    EXPECT_NE(s.message().find("ee_x, ee_y, ee_z, gripper_width"), std::string::npos) << s.message();
  }
  // The stage goes on: a right-sized state is served.
  msg::EncodedObservation e;
  EXPECT_TRUE(stage->Process(Obs(step, {0.f, 0.f, 0.2f, 0.056f}), &e).ok());
}

TEST_F(StateCheckpoints, NoDeclaredStateIgnoresTheReportedOne) {
  weights::Checkpoint ckpt;
  std::unique_ptr<EncoderStage> stage;
  Status s = Create(testing::FixtureDir(), &ckpt, &stage);  // the fixture as committed: no state section
  ASSERT_TRUE(s.ok()) << s.ToString();
  msg::EncodedObservation with, without;
  ASSERT_TRUE(stage->Process(Obs(0, {0.1f, 0.2f, 0.3f}), &with).ok());
  ASSERT_TRUE(stage->Process(Obs(1, {}), &without).ok());
  const Tensor empty = Tensor::Zeros(DType::kF32, {0, static_cast<uint32_t>(fx_.cfg.llm.hidden)});
  EXPECT_TRUE(with.state_tokens == empty);
  EXPECT_TRUE(without.state_tokens == empty);
  EXPECT_TRUE(with.visual_tokens == without.visual_tokens);
  EXPECT_TRUE(with.instruction_tokens == without.instruction_tokens);
  // Transport validation still applies: a non-finite state is refused.
  msg::EncodedObservation e;
  EXPECT_EQ(stage->Process(Obs(2, {0.1f, NAN}), &e).code(), ErrorCode::kNonFinite);
}

TEST_F(StateCheckpoints, LoadErrorsNameWhatIsMissing) {
  struct Case {
    const char* name;
    bool declare, projector;
    nlohmann::json stats;
    const char* want;
  };
  const Case cases[] = {
      {"no_projector", true, false, kStats, "state_projector.weight"},
      {"undeclared_projector", false, true, kStats, "declares no state"},
      {"no_stats", true, true, nullptr, "state"},
      {"short_stats", true, true, {{"mean", {0.0, 0.0, 0.0}}, {"std", {1.0, 1.0, 1.0}}}, "mean has 3"},
      {"zero_std", true, true, {{"mean", {0.0, 0.0, 0.0, 0.0}}, {"std", {1.0, 1.0, 0.0, 1.0}}}, "std[2]"},
      {"negative_std", true, true, {{"mean", {0.0, 0.0, 0.0, 0.0}}, {"std", {1.0, -1.0, 1.0, 1.0}}}, "std[1]"},
  };
  for (const Case& c : cases) {
    weights::Checkpoint ckpt;
    std::unique_ptr<EncoderStage> stage;
    const Status s = Create(Make(c.name, c.declare, c.projector, c.stats), &ckpt, &stage);
    EXPECT_FALSE(s.ok()) << c.name;
    EXPECT_NE(s.message().find(c.want), std::string::npos) << c.name << ": " << s.message();
  }
}

}  // namespace
}  // namespace lamem::encoder

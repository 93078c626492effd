// The model library (lamem/model.h) on the committed checkpoints: what a
// user embedding it relies on. Identity with the distributed pipeline is
// tests/pipeline_test.cc; parity with PyTorch is checkpoint_parity_test.
#include <gtest/gtest.h>

#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <string>
#include <unistd.h>
#include <vector>

#include "lamem/model.h"

namespace lamem {
namespace {

std::string Source() {
  const char* s = std::getenv("LAMEM_SOURCE_DIR");
  return s && *s ? s : ".";
}

std::vector<uint8_t> Frame(int i) {
  char name[64];
  std::snprintf(name, sizeof name, "/tests/fixtures/checkpoint_parity/frame_%02d.png", i);
  std::ifstream f(Source() + name, std::ios::binary);
  return {std::istreambuf_iterator<char>(f), std::istreambuf_iterator<char>()};
}

Observation Obs(int i, std::vector<float> state = {}) {
  Observation o;
  o.image = Frame(i);
  o.instruction = "place the yellow block on the blue plate";
  o.state = std::move(state);
  return o;
}

const std::vector<float> kState{-0.025f, -0.17f, 0.205f, 0.056f};

TEST(Model, DefaultCheckpointSteps) {
  std::unique_ptr<Model> model;
  Status s = Model::Load(Source() + "/checkpoints/tiny-tabletop", &model);
  ASSERT_TRUE(s.ok()) << s.ToString();
  EXPECT_EQ(model->id(), "tiny-tabletop");
  EXPECT_FALSE(model->summary().empty());
  EXPECT_EQ(model->summary().find('\n'), std::string::npos);
  EXPECT_TRUE(model->uses_memory());  // the default is a memory policy (docs/RESULTS.md)
  ASSERT_TRUE(model->Warmup().ok());
  std::unique_ptr<Episode> e;
  ASSERT_TRUE(model->OpenEpisode(3, &e).ok());
  ActionChunk a;
  ASSERT_TRUE(e->Step(Obs(0, kState), 11, &a).ok());
  EXPECT_EQ(a.horizon, 16);
  EXPECT_EQ(a.dim, 7);
  EXPECT_EQ(a.actions.size(), 16u * 7u);
  EXPECT_EQ(a.representation, ActionChunk::Representation::kAbsolute);
  EXPECT_EQ(e->steps(), 1);
  EXPECT_GT(e->last_times().total(), 0.0);
  // Another seed, another noise: another chunk; the same seed, the same chunk.
  std::unique_ptr<Episode> f;
  ASSERT_TRUE(model->OpenEpisode(4, &f).ok());
  ActionChunk b, c;
  ASSERT_TRUE(f->Step(Obs(0, kState), 12, &b).ok());
  EXPECT_NE(a.actions, b.actions);
  std::unique_ptr<Episode> g;
  ASSERT_TRUE(model->OpenEpisode(5, &g).ok());
  ASSERT_TRUE(g->Step(Obs(0, kState), 11, &c).ok());
  EXPECT_EQ(a.actions, c.actions);
}

TEST(Model, BadInputIsRefusedAndChangesNothing) {
  std::unique_ptr<Model> model;
  ASSERT_TRUE(Model::Load(Source() + "/checkpoints/tiny-tabletop", &model).ok());
  std::unique_ptr<Episode> e;
  ASSERT_TRUE(model->OpenEpisode(1, &e).ok());
  std::unique_ptr<Episode> twice;
  EXPECT_EQ(model->OpenEpisode(1, &twice).code(), ErrorCode::kDuplicate);
  ActionChunk a;
  Status s = e->Step(Obs(0, {1.f, 2.f}), 11, &a);  // the checkpoint declares 4 state values
  EXPECT_EQ(s.code(), ErrorCode::kInvalidArgument);
  EXPECT_NE(s.message().find("observation.state"), std::string::npos) << s.message();
  Observation broken = Obs(0, kState);
  broken.image.resize(100);  // a truncated PNG
  EXPECT_EQ(e->Step(broken, 11, &a).code(), ErrorCode::kInvalidArgument);
  Observation raw = Obs(0, kState);
  raw.format = Observation::Format::kRawRgb8;
  raw.width = raw.height = 112;  // 112 x 112 x 3 bytes needed, a PNG's given
  EXPECT_FALSE(e->Step(raw, 11, &a).ok());
  EXPECT_EQ(e->steps(), 0);
  ASSERT_TRUE(e->Step(Obs(0, kState), 11, &a).ok());
  EXPECT_EQ(e->steps(), 1);
}

// Memory on (tiny-untrained: both vaults): an episode stored in SQLite,
// the model dropped and loaded again, carries on with the chunks an
// uninterrupted episode gives.
TEST(Model, StoredEpisodeCarriesOnAfterReload) {
  const std::string ckpt = Source() + "/checkpoints/tiny-untrained";
  constexpr int kSteps = 6, kCut = 3;
  std::vector<ActionChunk> want(kSteps);
  {
    std::unique_ptr<Model> model;
    ASSERT_TRUE(Model::Load(ckpt, &model).ok());
    ASSERT_TRUE(model->uses_memory());
    ASSERT_TRUE(model->Warmup().ok());
    std::unique_ptr<Episode> e;
    ASSERT_TRUE(model->OpenEpisode(42, &e).ok());
    for (int t = 0; t < kSteps; ++t) ASSERT_TRUE(e->Step(Obs(t), 100 + t, &want[t]).ok());
    EXPECT_NE(want[kCut].actions, want[kCut - 1].actions);
  }
  const std::string path = std::filesystem::temp_directory_path() /
                           ("lamem-model-test-" + std::to_string(getpid()) + ".db");
  std::filesystem::remove(path);
  for (int run = 0; run < 2; ++run) {
    std::unique_ptr<VaultPersistence> vaults;
    ASSERT_TRUE(OpenSqliteVaults(path, &vaults).ok());
    std::unique_ptr<Model> model;
    ASSERT_TRUE(Model::Load(ckpt, &model, std::move(vaults)).ok());
    std::unique_ptr<Episode> e;
    ASSERT_TRUE(model->OpenEpisode(42, &e).ok());
    const int from = run == 0 ? 0 : kCut, to = run == 0 ? kCut : kSteps;
    ASSERT_EQ(e->steps(), from);
    for (int t = from; t < to; ++t) {
      ActionChunk got;
      ASSERT_TRUE(e->Step(Obs(t), 100 + t, &got).ok());
      EXPECT_EQ(got.actions, want[t].actions) << "step " << t << " after " << (run ? "a reload" : "no reload");
    }
  }
  std::filesystem::remove(path);
  std::filesystem::remove(path + "-wal");
  std::filesystem::remove(path + "-shm");
}

TEST(Model, MissingCheckpointIsNotFound) {
  std::unique_ptr<Model> model;
  Status s = Model::Load(Source() + "/checkpoints/no-such-checkpoint", &model);
  EXPECT_FALSE(s.ok());
  EXPECT_EQ(model, nullptr);
}

}  // namespace
}  // namespace lamem

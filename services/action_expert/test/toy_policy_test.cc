// The whole C++ engine -- encoder, memory (lamem_memory), weaver, DiT with
// DDIM + CFG, un-normalisation -- driving the toy-reach task of
// training/lab/train_tiny.py with the checkpoint that script trained
// (tests/fixtures/tiny-toy). The instructed direction must be followed and the
// gripper schedule (closed for the first half of the episode, which the image
// does not show: it needs the memory) reproduced far above chance.
#include <gtest/gtest.h>

#include <cstdio>
#include <cstdlib>
#include <memory>

#include "common/model/checkpoint.h"
#include "services/action_expert/action_expert.h"
#include "services/encoder/encoder.h"
#include "services/memory/memory_module.h"
#include "services/reasoner/weaver.h"

namespace lamem {
namespace {

constexpr int kEpisode = 12, kHorizon = 16;
constexpr float kStep = 0.02f;

// Same drawing as train_tiny.render: grey table, a size/8 square at pos.
void Render(int size, const uint8_t rgb[3], const float pos[2], std::vector<uint8_t>* img) {
  img->assign(static_cast<size_t>(size) * size * 3, 128);
  const int s = size / 8;
  const int x0 = static_cast<int>(pos[0] * (size - s)), y0 = static_cast<int>(pos[1] * (size - s));
  for (int y = y0; y < y0 + s; ++y)
    for (int x = x0; x < x0 + s; ++x)
      for (int c = 0; c < 3; ++c) (*img)[(static_cast<size_t>(y) * size + x) * 3 + c] = rgb[c];
}

TEST(ToyPolicy, TrainedTinyFollowsInstructionsWithMemory) {
  const char* src = std::getenv("LAMEM_SOURCE_DIR");
  const char* over = std::getenv("LAMEM_TOY_CHECKPOINT");  // another trained checkpoint
  weights::Checkpoint ck;
  Status s = weights::OpenCheckpoint(over ? over : std::string(src ? src : ".") + "/tests/fixtures/tiny-toy", &ck);
  ASSERT_TRUE(s.ok()) << s.ToString();
  const ModelConfig& c = ck.config;
  encoder::Encoder enc;
  reasoner::Weaver weaver;
  action_expert::ActionExpert expert;
  ASSERT_TRUE(enc.Load(*ck.weights, c, ck.tokenizer_path).ok());
  ASSERT_TRUE(weaver.Load(*ck.weights, c).ok());
  ASSERT_TRUE(expert.Load(*ck.weights, c).ok());
  memory::MemoryDims dims;
  ASSERT_TRUE(memory::MemoryDims::FromConfig(c, &dims).ok());
  std::unique_ptr<memory::MemoryModel> mm;
  s = memory::MemoryModel::Load(dims, *ck.weights, &mm);
  ASSERT_TRUE(s.ok()) << s.ToString();
  action_expert::ActionStats stats;
  ASSERT_TRUE(action_expert::LoadActionStats(ck.statistics_path, "", c.action_expert.action_dim, &stats).ok());

  struct Color { const char* name; uint8_t rgb[3]; };
  const Color colors[] = {{"red", {220, 40, 40}}, {"green", {40, 180, 60}}, {"blue", {40, 70, 220}},
                          {"yellow", {230, 210, 40}}};
  struct Dir { const char* name; int dx, dy; };
  const Dir dirs[] = {{"to the left", -1, 0}, {"to the right", 1, 0}, {"up", 0, -1}, {"down", 0, 1}};
  int dir_ok = 0, dir_n = 0, grip_ok = 0, grip_n = 0;
  std::vector<uint8_t> img;
  nn::Mat x_t, prompt, z, actions;
  std::vector<int> ids;
  memory::MemoryReadout ro;
  for (int ep = 0; ep < 8; ++ep) {
    const Color& col = colors[ep % 4];
    const Dir& d = dirs[(ep * 3 + ep / 4) % 4];
    float pos[2] = {0.35f + 0.04f * (ep % 5), 0.6f - 0.03f * (ep % 4)};
    memory::MemoryModule memory(mm.get());
    ASSERT_TRUE(enc.EncodeInstruction(std::string("move the ") + col.name + " block " + d.name, &ids, &prompt).ok());
    for (int t = 0; t < kEpisode; ++t) {
      Render(c.image_size, col.rgb, pos, &img);
      enc.EncodeResized(img.data(), &x_t);
      s = memory.Read(t, x_t, prompt, &ro);
      ASSERT_TRUE(s.ok()) << s.ToString();
      s = weaver.Forward(prompt, x_t, nullptr, c.memory.use_short ? &ro.m_short : nullptr,
                         c.memory.use_long ? &ro.m_long : nullptr, &z);
      ASSERT_TRUE(s.ok()) << s.ToString();
      ASSERT_TRUE(expert.Sample(z, 1000 + 100 * ep + t, &actions).ok());
      ASSERT_TRUE(action_expert::Unnormalize(stats, &actions).ok());
      const int axis = d.dx ? 0 : 1;
      const int want = d.dx ? d.dx : d.dy;
      dir_ok += (actions.at(0, axis) > 0) == (want > 0);
      ++dir_n;
      for (int k = 0; k < kHorizon; ++k) {
        grip_ok += actions.at(k, 6) == (t + k < kEpisode / 2 ? 1.f : 0.f);
        ++grip_n;
      }
      ASSERT_TRUE(memory.Write(t, x_t, z).ok());
      pos[0] = std::min(1.f, std::max(0.f, pos[0] + kStep * d.dx));
      pos[1] = std::min(1.f, std::max(0.f, pos[1] + kStep * d.dy));
    }
  }
  const double dir_acc = double(dir_ok) / dir_n, grip_acc = double(grip_ok) / grip_n;
  std::printf("toy policy (C++ engine): direction accuracy %.3f, gripper accuracy %.3f over %d steps\n", dir_acc,
              grip_acc, dir_n);
  EXPECT_GT(dir_acc, 0.85);   // chance: 0.5
  EXPECT_GT(grip_acc, 0.75);  // always-open or always-closed: ~0.5
}

}  // namespace
}  // namespace lamem

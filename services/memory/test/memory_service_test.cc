// MemoryService across a restart: a process that served step t's read and
// died before step t's write is replaced by one that reloads the store, asks
// for the lost write (VaultState), recovers the curator's unit from the
// stored reply and goes on with exactly the uninterrupted service's tokens.
#include "services/memory/memory_service.h"

#include <gtest/gtest.h>

#include <vector>

#include "common/service/tensor_mat.h"
#include "common/subprocess.h"
#include "services/memory/test/fixture_util.h"

namespace lamem::memory {
namespace {

struct Recorder : MemoryOutbox {
  std::vector<msg::MemoryTokens> tokens;
  std::vector<msg::VaultState> states;
  std::vector<Status> errors;
  void PublishTokens(const msg::MemoryTokens& m) override { tokens.push_back(m); }
  void PublishVaultState(const msg::VaultState& v) override { states.push_back(v); }
  void ReportError(int64_t, int32_t, const Status& s) override { errors.push_back(s); }
};

class MemoryServiceRestart : public ::testing::Test, protected testing::SequenceFixture {
 protected:
  void SetUp() override {
    LoadSequence();
    ASSERT_GE(xs_.rows(), 4);
  }

  std::unique_ptr<MemoryService> Open(const std::string& path, Recorder* out) {
    std::unique_ptr<MemoryModel> model;
    EXPECT_TRUE(MemoryModel::Load(dims_, *st_, &model).ok());
    std::unique_ptr<VaultStore> store;
    EXPECT_TRUE(VaultStore::Open(path, false, &store).ok());
    std::unique_ptr<MemoryService> s;
    Status st = MemoryService::Create(ModelConfig{}, std::move(model), std::move(store), {}, out, &s);
    EXPECT_TRUE(st.ok()) << st.ToString();
    return s;
  }
  msg::EncodedObservation Encoded(int t) const {
    msg::EncodedObservation e;
    e.episode_id = kEpisode;
    e.step = t;
    e.visual_tokens = service::MatToTensor(X(t));
    e.instruction_tokens = service::MatToTensor(instr_);
    return e;
  }
  msg::ActionTokens Tokens(int t) const {
    msg::ActionTokens a;
    a.episode_id = kEpisode;
    a.step = t;
    a.action_tokens = service::MatToTensor(H(t));
    return a;
  }
  static msg::EpisodeControl Start() {
    msg::EpisodeControl c;
    c.episode_id = kEpisode;
    c.command = static_cast<uint8_t>(msg::EpisodeCommand::kStart);
    c.instruction = "stack the blocks";
    return c;
  }

  static constexpr int64_t kEpisode = 42;
};

TEST_F(MemoryServiceRestart, AWriteLostWithTheProcessIsAskedForAndRecovered) {
  // The uninterrupted reference: steps 0..3, each read then written.
  Recorder ref;
  auto uninterrupted = Open(MakeTempDir("lamem-mem") + "/vaults.db", &ref);
  uninterrupted->OnControl(Start());
  for (int t = 0; t < 4; ++t) {
    uninterrupted->OnEncoded(Encoded(t));
    uninterrupted->OnActionTokens(Tokens(t));
  }
  ASSERT_TRUE(ref.errors.empty()) << ref.errors[0].ToString();
  ASSERT_EQ(ref.tokens.size(), 4u);

  const std::string path = MakeTempDir("lamem-mem") + "/vaults.db";
  {  // The first process: steps 0 and 1 complete, step 2 read, then it dies before step 2's write.
    Recorder first;
    auto s = Open(path, &first);
    s->OnControl(Start());
    for (int t = 0; t < 2; ++t) {
      s->OnEncoded(Encoded(t));
      s->OnActionTokens(Tokens(t));
    }
    s->OnEncoded(Encoded(2));
    ASSERT_EQ(first.tokens.size(), 3u);
    ASSERT_TRUE(first.errors.empty()) << first.errors[0].ToString();
  }
  Recorder second;
  auto s = Open(path, &second);
  ASSERT_EQ(s->open_episodes(), 1u);
  // Reload says where the store stands: step 1.
  ASSERT_EQ(second.states.size(), 1u);
  EXPECT_EQ(second.states[0].last_step, 1);
  EXPECT_TRUE(second.states[0].open);
  // The robot moved on to step 3: its read waits for step 2's write and asks again.
  s->OnEncoded(Encoded(3));
  EXPECT_TRUE(second.tokens.empty());
  ASSERT_EQ(second.states.size(), 2u);
  EXPECT_EQ(second.states[1].last_step, 1);
  // The reasoner resends ActionTokens(2): X_2 is gone, its unit comes from the stored reply.
  s->OnActionTokens(Tokens(2));
  ASSERT_TRUE(second.errors.empty()) << second.errors[0].ToString();
  ASSERT_EQ(second.tokens.size(), 1u);
  EXPECT_EQ(second.states.back().last_step, 2);
  EXPECT_TRUE(second.tokens[0].memory_short == ref.tokens[3].memory_short);
  EXPECT_TRUE(second.tokens[0].memory_long == ref.tokens[3].memory_long);
  EXPECT_TRUE(second.tokens[0].trace == ref.tokens[3].trace);
  // And the episode carries on.
  s->OnActionTokens(Tokens(3));
  EXPECT_TRUE(second.errors.empty());
  EXPECT_EQ(second.states.back().last_step, 3);
}

TEST_F(MemoryServiceRestart, AnExpiredReadAsksAgainForTheWriteItWaitedFor) {
  Recorder out;
  auto s = Open(MakeTempDir("lamem-mem") + "/vaults.db", &out);
  s->OnControl(Start());
  const auto t0 = MemoryService::Clock::now();
  s->OnEncoded(Encoded(0), t0);
  s->OnEncoded(Encoded(1), t0);  // waits for step 0's write, which never comes
  const size_t states = out.states.size();
  s->Tick(t0 + std::chrono::seconds(1));
  EXPECT_TRUE(out.errors.empty());
  EXPECT_EQ(out.states.size(), states);
  s->Tick(t0 + std::chrono::seconds(4));
  ASSERT_EQ(out.errors.size(), 1u);
  EXPECT_EQ(out.errors[0].code(), ErrorCode::kOutOfOrder);
  ASSERT_EQ(out.states.size(), states + 1);
  EXPECT_EQ(out.states.back().last_step, -1);
}

}  // namespace
}  // namespace lamem::memory

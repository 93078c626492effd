// MemoryService across a restart: a process that served step t's read and
// died before step t's write is replaced by one that reloads the store, asks
// for the lost write (VaultState), recovers the curator's unit from the
// stored reply and goes on with exactly the uninterrupted service's tokens.
#include "services/memory/memory_service.h"

#include <gtest/gtest.h>
#include <sqlite3.h>

#include <vector>

#include "common/service/tensor_mat.h"
#include "common/subprocess.h"
#include "services/memory/test/service_inputs.h"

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

class MemoryServiceRestart : public ::testing::Test, protected testing::ServiceInputs {
 protected:
  void SetUp() override {
    LoadSequence();
    ASSERT_GE(xs_.rows(), 4);
  }

  std::unique_ptr<MemoryService> Open(const std::string& path, Recorder* out, MemoryServiceOptions o = {}) {
    std::unique_ptr<MemoryModel> model;
    EXPECT_TRUE(MemoryModel::Load(dims_, *st_, &model).ok());
    std::unique_ptr<VaultStore> store;
    EXPECT_TRUE(VaultStore::Open(path, false, &store).ok());
    std::unique_ptr<MemoryService> s;
    Status st = MemoryService::Create(ModelConfig{}, std::move(model), std::move(store), o, out, &s);
    EXPECT_TRUE(st.ok()) << st.ToString();
    return s;
  }
  msg::EncodedObservation Encoded(int t, int64_t episode = kEpisode) const { return EncodedOf(episode, t); }
  msg::ActionTokens Tokens(int t, int64_t episode = kEpisode) const { return TokensOf(episode, t); }
  static msg::EpisodeControl Start(int64_t episode = kEpisode,
                                   msg::EpisodeCommand command = msg::EpisodeCommand::kStart) {
    msg::EpisodeControl c;
    c.episode_id = episode;
    c.command = static_cast<uint8_t>(command);
    c.stamp_ns = std::chrono::duration_cast<std::chrono::nanoseconds>(
                     std::chrono::system_clock::now().time_since_epoch()).count();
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

// One damaged unit: its episode is quarantined with CORRUPT_DATA, the other
// episode of the store serves on unchanged; a reset starts the damaged one afresh.
TEST_F(MemoryServiceRestart, ADamagedEpisodeIsQuarantinedAndTheOthersServe) {
  const std::string path = MakeTempDir("lamem-mem") + "/vaults.db";
  Recorder ref;
  {
    auto s = Open(path, &ref);
    for (int64_t ep : {kEpisode, kEpisode + 1}) {
      s->OnControl(Start(ep));
      for (int t = 0; t < 2; ++t) {
        s->OnEncoded(Encoded(t, ep));
        s->OnActionTokens(Tokens(t, ep));
      }
    }
    ASSERT_TRUE(ref.errors.empty()) << ref.errors[0].ToString();
  }
  {
    sqlite3* db;
    ASSERT_EQ(sqlite3_open(path.c_str(), &db), SQLITE_OK);
    // A byte inside a value float (same length, still decodes): only the checksum sees it.
    ASSERT_EQ(sqlite3_exec(db,
                           "UPDATE units SET record = substr(record, 1, 40) || x'77' || substr(record, 42) "
                           "WHERE episode_id = 42 AND vault = 1 AND unit_id = 0",
                           nullptr, nullptr, nullptr),
              SQLITE_OK);
    ASSERT_EQ(sqlite3_changes(db), 1);
    sqlite3_close(db);
  }
  Recorder out;
  auto s = Open(path, &out);
  ASSERT_EQ(s->quarantined().size(), 1u);
  EXPECT_EQ(s->quarantined().at(kEpisode).code(), ErrorCode::kCorruptData);
  EXPECT_EQ(s->open_episodes(), 1u);
  s->OnEncoded(Encoded(2, kEpisode));
  ASSERT_EQ(out.errors.size(), 1u);
  EXPECT_EQ(out.errors[0].code(), ErrorCode::kCorruptData);
  EXPECT_NE(out.errors[0].message().find("long unit 0: unit record fails its checksum"), std::string::npos)
      << out.errors[0].message();
  s->OnActionTokens(Tokens(2, kEpisode));
  s->OnControl(Start(kEpisode));
  EXPECT_EQ(out.errors.size(), 3u);
  for (const auto& e : out.errors) EXPECT_EQ(e.code(), ErrorCode::kCorruptData);
  EXPECT_TRUE(out.tokens.empty());
  // The other episode carries on.
  s->OnEncoded(Encoded(2, kEpisode + 1));
  ASSERT_EQ(out.tokens.size(), 1u);
  EXPECT_EQ(out.tokens[0].episode_id, kEpisode + 1);
  EXPECT_EQ(out.errors.size(), 3u);
  // A reset replayed from before this process (the control topic's history) changes nothing.
  msg::EpisodeControl old_reset = Start(kEpisode, msg::EpisodeCommand::kReset);
  old_reset.stamp_ns -= 3600'000'000'000;
  s->OnControl(old_reset);
  EXPECT_EQ(s->quarantined().size(), 1u);
  ASSERT_EQ(out.errors.size(), 4u);
  out.errors.pop_back();
  // A reset sent now starts the damaged episode afresh, as a new one.
  s->OnControl(Start(kEpisode, msg::EpisodeCommand::kReset));
  EXPECT_TRUE(s->quarantined().empty());
  s->OnEncoded(Encoded(0, kEpisode));
  ASSERT_EQ(out.tokens.size(), 2u);
  EXPECT_TRUE(out.tokens[1].memory_short == ref.tokens[0].memory_short);
  EXPECT_EQ(out.errors.size(), 3u);
}

TEST_F(MemoryServiceRestart, StartsBeyondTheCapAreRefused) {
  Recorder out;
  MemoryServiceOptions o;
  o.max_open_episodes = 2;
  auto s = Open(MakeTempDir("lamem-mem") + "/vaults.db", &out, o);
  for (int64_t ep = 1; ep <= 4; ++ep) s->OnControl(Start(ep));
  EXPECT_EQ(s->open_episodes(), 2u);
  ASSERT_EQ(out.errors.size(), 2u);
  for (const auto& e : out.errors) {
    EXPECT_EQ(e.code(), ErrorCode::kResourceExhausted);
    EXPECT_NE(e.message().find("--max-open-episodes"), std::string::npos) << e.message();
  }
  // Ending one makes room.
  s->OnControl(Start(1, msg::EpisodeCommand::kEnd));
  s->OnControl(Start(3));
  EXPECT_EQ(s->open_episodes(), 2u);
  EXPECT_EQ(out.errors.size(), 2u);
}

TEST_F(MemoryServiceRestart, AnIdleEpisodeIsDroppedFromMemoryAndReloadedWhenAskedFor) {
  Recorder ref;
  auto uninterrupted = Open(MakeTempDir("lamem-mem") + "/vaults.db", &ref);
  uninterrupted->OnControl(Start());
  for (int t = 0; t < 3; ++t) {
    uninterrupted->OnEncoded(Encoded(t));
    uninterrupted->OnActionTokens(Tokens(t));
  }
  Recorder out;
  MemoryServiceOptions o;
  o.idle_timeout = std::chrono::seconds(10);
  auto s = Open(MakeTempDir("lamem-mem") + "/vaults.db", &out, o);
  const auto t0 = MemoryService::Clock::now();
  s->OnControl(Start());
  for (int t = 0; t < 2; ++t) {
    s->OnEncoded(Encoded(t), t0);
    s->OnActionTokens(Tokens(t), t0);
  }
  s->Tick(t0 + std::chrono::seconds(5));
  EXPECT_EQ(s->open_episodes(), 1u);
  s->Tick(t0 + std::chrono::seconds(11));
  EXPECT_EQ(s->open_episodes(), 0u) << "an idle episode must be freed";
  s->OnEncoded(Encoded(2), t0 + std::chrono::seconds(12));
  s->OnActionTokens(Tokens(2), t0 + std::chrono::seconds(12));
  ASSERT_TRUE(out.errors.empty()) << out.errors[0].ToString();
  EXPECT_EQ(s->open_episodes(), 1u);
  ASSERT_EQ(out.tokens.size(), 3u);
  EXPECT_TRUE(out.tokens[2].memory_short == ref.tokens[2].memory_short);
  EXPECT_TRUE(out.tokens[2].memory_long == ref.tokens[2].memory_long);
}

}  // namespace
}  // namespace lamem::memory

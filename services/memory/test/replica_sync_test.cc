// MemoryService replicas: state transfer between two services of one shard,
// wired through an in-test bus instead of DDS (memory_service.h "Replicas").
//  * a replica started on an empty store buffers its inputs, installs the
//    live peer's snapshots, then answers exactly as the peer does;
//  * a gap (inputs the replica never received) is filled from the peer
//    without an error; a lost observation behind later ones asks at once,
//    a write waiting for its observation only after gap_after;
//  * a damaged snapshot is refused before anything is installed;
//  * an episode damaged in the replica's own store (quarantined) is
//    replaced by the peer's intact copy, without an error;
//  * with no peer answering it behaves as a single memory service.
#include <gtest/gtest.h>
#include <sqlite3.h>

#include <vector>

#include "common/subprocess.h"
#include "services/memory/memory_service.h"
#include "services/memory/test/service_inputs.h"

namespace lamem::memory {
namespace {

using Clock = MemoryService::Clock;
using namespace std::chrono_literals;

struct Bus : MemoryOutbox {
  std::vector<msg::MemoryTokens> tokens;
  std::vector<msg::VaultState> states;
  std::vector<Status> errors;
  std::vector<msg::MemorySync> asks, answers;
  void PublishTokens(const msg::MemoryTokens& m) override { tokens.push_back(m); }
  void PublishVaultState(const msg::VaultState& v) override { states.push_back(v); }
  void ReportError(int64_t, int32_t, const Status& s) override { errors.push_back(s); }
  void PublishSyncRequest(const msg::MemorySync& r) override { asks.push_back(r); }
  void PublishSync(const msg::MemorySync& s) override { answers.push_back(s); }
};

// Delivers everything `from` asked to `to`, and `to`'s answers back to `from`.
void Pump(MemoryService& from, Bus& from_out, MemoryService& to, Bus& to_out, Clock::time_point now) {
  for (auto& r : from_out.asks) to.OnSyncRequest(r);
  from_out.asks.clear();
  for (auto& s : to_out.answers) from.OnSync(std::move(s), now);
  to_out.answers.clear();
}

bool SameTokens(const msg::MemoryTokens& a, const msg::MemoryTokens& b) {
  return a.episode_id == b.episode_id && a.step == b.step && a.memory_short == b.memory_short &&
         a.memory_long == b.memory_long && a.trace == b.trace;
}

class ReplicaSync : public ::testing::Test, protected testing::ServiceInputs {
 protected:
  void SetUp() override {
    LoadSequence();
    ASSERT_GE(xs_.rows(), 8);
  }
  std::unique_ptr<MemoryService> Open(int replica, Bus* out, std::string path = "") {
    std::unique_ptr<MemoryModel> model;
    EXPECT_TRUE(MemoryModel::Load(dims_, *st_, &model).ok());
    std::unique_ptr<VaultStore> store;
    if (path.empty()) path = MakeTempDir("lamem-replica") + "/vaults.db";
    EXPECT_TRUE(VaultStore::Open(path, false, &store).ok());
    MemoryServiceOptions o;
    o.replica = replica;
    o.num_replicas = 2;
    o.instance_id = 100 + replica;
    std::unique_ptr<MemoryService> s;
    Status st = MemoryService::Create(ModelConfig{}, std::move(model), std::move(store), o, out, &s);
    EXPECT_TRUE(st.ok()) << st.ToString();
    return s;
  }
  // Both replicas started the episode and served steps 0 .. steps-1 alike.
  void OpenBothAt(int steps, std::unique_ptr<MemoryService>* a, Bus* a_out, std::unique_ptr<MemoryService>* b,
                  Bus* b_out) {
    *a = Open(0, a_out);
    *b = Open(1, b_out);
    for (auto* s : {a->get(), b->get()}) {
      s->OnControl(Start());
      for (int t = 0; t < steps; ++t) {
        s->OnEncoded(Encoded(t));
        s->OnActionTokens(Tokens(t));
      }
    }
  }
  msg::EncodedObservation Encoded(int t) const { return EncodedOf(kEpisode, t); }
  msg::ActionTokens Tokens(int t) const { return TokensOf(kEpisode, t); }
  static msg::EpisodeControl Start() {
    msg::EpisodeControl c;
    c.episode_id = kEpisode;
    c.command = static_cast<uint8_t>(msg::EpisodeCommand::kStart);
    c.instruction = "stack the blocks";
    return c;
  }
  static constexpr int64_t kEpisode = 77;
};

TEST_F(ReplicaSync, AReplicaOnAnEmptyStoreCatchesUpAndAnswersAsItsPeer) {
  Bus a_out, b_out;
  auto a = Open(0, &a_out);
  a->OnControl(Start());
  for (int t = 0; t < 4; ++t) {
    a->OnEncoded(Encoded(t));
    a->OnActionTokens(Tokens(t));
  }
  a->OnEncoded(Encoded(4));  // read served, write still to come
  ASSERT_TRUE(a_out.errors.empty()) << a_out.errors[0].ToString();

  auto b = Open(1, &b_out);
  const auto t0 = Clock::now();
  b->BeginCatchUp(t0);
  EXPECT_TRUE(b->catching_up());
  b->OnControl(Start());          // the robot's control history, replayed to the new reader
  b->OnActionTokens(Tokens(4));   // live inputs meanwhile: buffered
  a->OnActionTokens(Tokens(4));
  b->Tick(t0);                    // asks for every open episode
  ASSERT_EQ(b_out.asks.size(), 1u);
  EXPECT_EQ(b_out.asks[0].episode_id, -1);
  Pump(*b, b_out, *a, a_out, t0);
  EXPECT_FALSE(b->catching_up());
  ASSERT_TRUE(b_out.errors.empty()) << b_out.errors[0].ToString();
  ASSERT_EQ(b->open_episodes(), 1u);
  // From here both get the same inputs and give the same answers.
  const size_t a0 = a_out.tokens.size(), b0 = b_out.tokens.size();
  for (int t = 5; t < 8; ++t) {
    a->OnEncoded(Encoded(t));
    b->OnEncoded(Encoded(t));
    a->OnActionTokens(Tokens(t));
    b->OnActionTokens(Tokens(t));
  }
  ASSERT_TRUE(b_out.errors.empty()) << b_out.errors[0].ToString();
  ASSERT_EQ(a_out.tokens.size(), a0 + 3);
  ASSERT_EQ(b_out.tokens.size(), b0 + 3);
  for (size_t i = 0; i < 3; ++i) EXPECT_TRUE(SameTokens(a_out.tokens[a0 + i], b_out.tokens[b0 + i])) << i;
  EXPECT_EQ(b_out.states.back().last_step, 7);
}

TEST_F(ReplicaSync, AGapIsFilledFromThePeerWithoutAnError) {
  Bus a_out, b_out;
  std::unique_ptr<MemoryService> a, b;
  OpenBothAt(3, &a, &a_out, &b, &b_out);
  // B misses step 3 entirely (it was not matched yet, or its write was
  // acknowledged by A before B's restart): only A serves it.
  a->OnEncoded(Encoded(3));
  a->OnActionTokens(Tokens(3));
  const auto t0 = Clock::now();
  a->OnEncoded(Encoded(4), t0);
  b->OnEncoded(Encoded(4), t0);  // parked: step 3's write never comes to B
  // Step 4's observation came and step 3's never did: one writer's samples
  // arrive in order, so it is lost, and B asks at once.
  b->Tick(t0 + 10ms);
  ASSERT_EQ(b_out.asks.size(), 1u);
  EXPECT_EQ(b_out.asks[0].episode_id, kEpisode);
  Pump(*b, b_out, *a, a_out, t0 + 10ms);
  // B now holds A's state; its parked read 4 is A's read 4, answered the same.
  ASSERT_TRUE(b_out.errors.empty()) << b_out.errors[0].ToString();
  ASSERT_FALSE(b_out.tokens.empty());
  EXPECT_TRUE(SameTokens(b_out.tokens.back(), a_out.tokens.back()));
  a->OnActionTokens(Tokens(4));
  b->OnActionTokens(Tokens(4));
  a->OnEncoded(Encoded(5));
  b->OnEncoded(Encoded(5));
  EXPECT_TRUE(SameTokens(b_out.tokens.back(), a_out.tokens.back()));
  b->Tick(t0 + 10s);
  EXPECT_TRUE(b_out.errors.empty()) << b_out.errors[0].ToString();
}

TEST_F(ReplicaSync, AWriteWaitingForItsObservationIsAGapOnlyAfterGapAfter) {
  Bus a_out, b_out;
  std::unique_ptr<MemoryService> a, b;
  OpenBothAt(3, &a, &a_out, &b, &b_out);
  a->OnEncoded(Encoded(3));
  a->OnActionTokens(Tokens(3));
  const auto t0 = Clock::now();
  // The small write overtook the large observation (another topic): an
  // ordinary reordering at first, a gap once it waited gap_after.
  b->OnActionTokens(Tokens(3), t0);
  b->Tick(t0 + 100ms);
  EXPECT_TRUE(b_out.asks.empty());
  b->Tick(t0 + 500ms);
  ASSERT_EQ(b_out.asks.size(), 1u);
  Pump(*b, b_out, *a, a_out, t0 + 500ms);
  a->OnEncoded(Encoded(4));
  b->OnEncoded(Encoded(4));
  ASSERT_TRUE(b_out.errors.empty()) << b_out.errors[0].ToString();
  ASSERT_FALSE(b_out.tokens.empty());
  EXPECT_TRUE(SameTokens(b_out.tokens.back(), a_out.tokens.back()));
}

// replication_test's flake, by hand: B, stalled, lost step 4's observation
// (the writer's history had moved past it) and gets the later inputs at
// once; it must ask while the peer that has step 4 still lives.
TEST_F(ReplicaSync, AnObservationLostBehindLaterOnesIsAskedForAtOnce) {
  Bus a_out, b_out;
  std::unique_ptr<MemoryService> a, b;
  OpenBothAt(4, &a, &a_out, &b, &b_out);
  for (int t = 4; t < 7; ++t) {
    a->OnEncoded(Encoded(t));
    a->OnActionTokens(Tokens(t));
  }
  const auto t0 = Clock::now();
  for (int t = 4; t < 7; ++t) b->OnActionTokens(Tokens(t), t0);  // parked: no X_t
  b->OnEncoded(Encoded(5), t0);                                   // 4 never comes
  b->OnEncoded(Encoded(6), t0);
  b->Tick(t0 + 10ms);
  ASSERT_EQ(b_out.asks.size(), 1u);
  EXPECT_EQ(b_out.asks[0].episode_id, kEpisode);
  Pump(*b, b_out, *a, a_out, t0 + 10ms);
  ASSERT_TRUE(b_out.errors.empty()) << b_out.errors[0].ToString();
  EXPECT_EQ(b_out.states.back().last_step, 6);
  a->OnEncoded(Encoded(7));
  b->OnEncoded(Encoded(7));
  ASSERT_FALSE(b_out.tokens.empty());
  EXPECT_TRUE(SameTokens(b_out.tokens.back(), a_out.tokens.back()));
  b->Tick(t0 + 10s);
  EXPECT_TRUE(b_out.errors.empty()) << b_out.errors[0].ToString();
}

TEST_F(ReplicaSync, ADamagedSnapshotIsRefusedBeforeAnythingIsInstalled) {
  Bus a_out, b_out;
  auto a = Open(0, &a_out);
  a->OnControl(Start());
  a->OnEncoded(Encoded(0));
  a->OnActionTokens(Tokens(0));
  auto b = Open(1, &b_out);
  const auto t0 = Clock::now();
  b->BeginCatchUp(t0);
  b->Tick(t0);
  for (auto& r : b_out.asks) a->OnSyncRequest(r);
  ASSERT_EQ(a_out.answers.size(), 2u);  // the episode, then the end of the answer
  auto& snap = a_out.answers[0].snapshot;
  ASSERT_GT(snap.size(), 64u);
  snap[snap.size() / 2] ^= 0x5a;
  VaultStore::SnapshotInfo info;
  const std::string blob(snap.begin(), snap.end());
  EXPECT_EQ(VaultStore::CheckSnapshot(blob, &info).code(), ErrorCode::kCorruptData);
  for (auto& s : a_out.answers) b->OnSync(std::move(s), t0);
  EXPECT_FALSE(b->catching_up());
  EXPECT_EQ(b->open_episodes(), 0u);  // nothing installed
}

TEST_F(ReplicaSync, AnEpisodeDamagedInTheOwnStoreIsReplacedByThePeersCopy) {
  Bus a_out, b_out;
  auto a = Open(0, &a_out);
  const std::string b_path = MakeTempDir("lamem-replica") + "/vaults.db";
  {
    auto b = Open(1, &b_out, b_path);
    for (auto* s : {a.get(), b.get()}) {
      s->OnControl(Start());
      for (int t = 0; t < 3; ++t) {
        s->OnEncoded(Encoded(t));
        s->OnActionTokens(Tokens(t));
      }
    }
  }
  {  // one unit of B's copy rots on disk
    sqlite3* db;
    ASSERT_EQ(sqlite3_open(b_path.c_str(), &db), SQLITE_OK);
    ASSERT_EQ(sqlite3_exec(db, "UPDATE units SET crc = crc + 1 WHERE rowid = (SELECT MIN(rowid) FROM units)", nullptr,
                           nullptr, nullptr),
              SQLITE_OK);
    sqlite3_close(db);
  }
  b_out = Bus{};
  auto b = Open(1, &b_out, b_path);
  ASSERT_EQ(b->quarantined().size(), 1u);
  const auto t0 = Clock::now();
  b->OnEncoded(Encoded(3), t0);  // asks the peer instead of answering CORRUPT_DATA
  EXPECT_TRUE(b_out.errors.empty()) << b_out.errors[0].ToString();
  ASSERT_EQ(b_out.asks.size(), 1u);
  a->OnEncoded(Encoded(3), t0);
  Pump(*b, b_out, *a, a_out, t0);
  EXPECT_TRUE(b->quarantined().empty());
  ASSERT_EQ(b->open_episodes(), 1u);
  // The robot's retry of step 3 is answered as the peer answered it.
  b->OnEncoded(Encoded(3), t0);
  ASSERT_TRUE(b_out.errors.empty()) << b_out.errors[0].ToString();
  ASSERT_FALSE(b_out.tokens.empty());
  EXPECT_TRUE(SameTokens(b_out.tokens.back(), a_out.tokens.back()));
}

// A replica whose DDS delivers the control later than the data (a loaded
// host; replication_test on the fresh-clone CI): a write that comes before
// the episode's start waits for it, and inputs that come after the end are
// ignored; neither is reported to the robot, whom the peer served.
TEST_F(ReplicaSync, ALaggingReplicaParksWritesBeforeTheStartAndIgnoresInputsAfterTheEnd) {
  Bus a_out, b_out;
  auto a = Open(0, &a_out);
  auto b = Open(1, &b_out);
  a->OnControl(Start());
  a->OnEncoded(Encoded(0));
  a->OnActionTokens(Tokens(0));
  b->OnEncoded(Encoded(0));      // before its start: waits
  b->OnActionTokens(Tokens(0));  // before its start: waits too
  EXPECT_TRUE(b_out.errors.empty()) << b_out.errors[0].ToString();
  b->OnControl(Start());
  ASSERT_TRUE(b_out.errors.empty()) << b_out.errors[0].ToString();
  ASSERT_EQ(b_out.tokens.size(), 1u);
  EXPECT_TRUE(SameTokens(b_out.tokens[0], a_out.tokens[0]));
  ASSERT_FALSE(b_out.states.empty());
  EXPECT_EQ(b_out.states.back().last_step, 0);  // the parked write was applied
  msg::EpisodeControl end = Start();
  end.command = static_cast<uint8_t>(msg::EpisodeCommand::kEnd);
  b->OnControl(end);
  b->OnEncoded(Encoded(1));
  b->OnActionTokens(Tokens(1));
  EXPECT_TRUE(b_out.errors.empty()) << b_out.errors[0].ToString();
}

TEST_F(ReplicaSync, ReplicasStartedTogetherDoNotWaitForEachOther) {
  Bus a_out, b_out;
  auto a = Open(0, &a_out);
  auto b = Open(1, &b_out);
  const auto t0 = Clock::now();
  a->BeginCatchUp(t0);
  b->BeginCatchUp(t0);
  a->Tick(t0);
  b->Tick(t0);
  Pump(*a, a_out, *b, b_out, t0);  // B, catching up itself, says so: A serves from its own store
  EXPECT_FALSE(a->catching_up());
  EXPECT_TRUE(b->catching_up());
  Pump(*b, b_out, *a, a_out, t0);  // A, now live, answers B's question
  EXPECT_FALSE(b->catching_up());
  EXPECT_TRUE(a_out.errors.empty() && b_out.errors.empty());
}

TEST_F(ReplicaSync, WithNoPeerAnsweringItServesAsASingleService) {
  Bus out;
  auto b = Open(1, &out);
  const auto t0 = Clock::now();
  b->BeginCatchUp(t0);
  b->OnControl(Start());
  b->OnEncoded(Encoded(0), t0);
  b->Tick(t0);
  EXPECT_TRUE(out.tokens.empty());  // buffered
  b->Tick(t0 + 11s);                // catch_up_timeout passed: serves from its own store
  EXPECT_FALSE(b->catching_up());
  ASSERT_EQ(out.tokens.size(), 1u);
  const auto t1 = t0 + 11s;
  b->OnEncoded(Encoded(2), t1);  // step 1 never comes: a gap nobody can fill
  b->Tick(t1 + 500ms);           // asks; nobody answers
  EXPECT_TRUE(out.errors.empty());
  b->Tick(t1 + 2500ms);  // the question has timed out
  b->Tick(t1 + 3100ms);  // the ordinary order timeout: the single service's error
  ASSERT_EQ(out.errors.size(), 1u);
  EXPECT_EQ(out.errors[0].code(), ErrorCode::kOutOfOrder);
}

}  // namespace
}  // namespace lamem::memory

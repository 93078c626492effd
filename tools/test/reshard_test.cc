// lamem-reshard: every episode lands in the store of ShardOf(id, M), with its
// vaults and last reply unchanged; corrupt sources and non-empty targets are
// refused before anything is written.
#include <gtest/gtest.h>
#include <sys/stat.h>
#include <unistd.h>

#include <fstream>

#include "common/subprocess.h"
#include "services/memory/memory_service.h"
#include "services/memory/vault_store.h"

namespace lamem::memory {
namespace {

std::string Store(const std::string& dir, int i, int n) {
  return dir + "/vaults-shard" + std::to_string(i) + "of" + std::to_string(n) + ".db";
}

StoredEpisode MakeEpisode(int64_t id) {
  Vault s(4, 2, 3), l(4, 1, 3);
  for (int t = 0; t < 3 + id % 3; ++t) {
    std::vector<float> v(2 * 3), w(1 * 3);
    for (size_t i = 0; i < v.size(); ++i) v[i] = 0.25f * t - 0.1f * i + 0.01f * id;
    for (size_t i = 0; i < w.size(); ++i) w[i] = (t % 2 ? 1.f : -1.f) / (1.f + i + id);
    EXPECT_TRUE(s.AppendMeanKey(t, v.data()).ok());
    EXPECT_TRUE(l.AppendMeanKey(t, w.data()).ok());
  }
  StoredEpisode e;
  e.episode_id = id;
  e.open = id % 2 == 1;
  e.last_written_step = 2 + id % 3;
  e.seed = 1000 + id;
  e.instruction = "episode " + std::to_string(id);
  e.short_vault = s.Export();
  e.long_vault = l.Export();
  return e;
}

int RunReshard(std::vector<std::string> args, const std::string& dir, std::string* log) {
  args.insert(args.begin(), "lamem-reshard");
  ChildProcess p(args, dir + "/reshard.log");
  int status = p.Wait(std::chrono::seconds(60));
  *log = p.ReadLog();
  return status;
}

class Reshard : public ::testing::Test {
 protected:
  void SetUp() override {
    dir_ = MakeTempDir("lamem-reshard");
    ::mkdir((dir_ + "/old").c_str(), 0755);
    // Two shards holding episodes 1..12 where ShardOf(id, 2) puts them.
    std::unique_ptr<VaultStore> stores[2];
    for (int i = 0; i < 2; ++i) ASSERT_TRUE(VaultStore::Open(Store(dir_ + "/old", i, 2), false, &stores[i]).ok());
    for (int64_t id = 1; id <= 12; ++id) {
      VaultStore& st = *stores[ShardOf(id, 2)];
      ASSERT_TRUE(st.SaveEpisode(MakeEpisode(id)).ok());
      msg::MemoryTokens m;
      m.episode_id = id;
      m.step = 5;
      m.trace.short_unit_ids = {static_cast<int32_t>(id)};
      ASSERT_TRUE(st.SaveReply(m, Tensor::Zeros(DType::kF32, {1, 4})).ok());
    }
  }
  std::string dir_;
};

TEST_F(Reshard, EveryEpisodeMovesToItsNewShardUnchanged) {
  std::string log;
  ASSERT_EQ(RunReshard({"--from", dir_ + "/old", "--from-shards", "2", "--to", dir_ + "/new", "--shards", "3"}, dir_, &log), 0)
      << log;
  EXPECT_NE(log.find("resharded 12 episodes from 2 to 3 shards"), std::string::npos) << log;
  int seen = 0;
  for (int j = 0; j < 3; ++j) {
    std::unique_ptr<VaultStore> st;
    ASSERT_TRUE(VaultStore::Open(Store(dir_ + "/new", j, 3), false, &st).ok());
    std::vector<int64_t> ids;
    ASSERT_TRUE(st->ListEpisodes(&ids).ok());
    for (int64_t id : ids) {
      ++seen;
      EXPECT_EQ(ShardOf(id, 3), j) << "episode " << id;
      StoredEpisode got, want = MakeEpisode(id);
      ASSERT_TRUE(st->LoadEpisode(id, &got).ok());
      EXPECT_EQ(got.open, want.open);
      EXPECT_EQ(got.last_written_step, want.last_written_step);
      EXPECT_EQ(got.seed, want.seed);
      EXPECT_EQ(got.instruction, want.instruction);
      ASSERT_EQ(got.short_vault.units.size(), want.short_vault.units.size());
      ASSERT_EQ(got.long_vault.units.size(), want.long_vault.units.size());
      for (size_t u = 0; u < got.short_vault.units.size(); ++u) {
        EXPECT_EQ(got.short_vault.units[u].key, want.short_vault.units[u].key);  // bit-exact
        EXPECT_EQ(got.short_vault.units[u].value, want.short_vault.units[u].value);
      }
      msg::MemoryTokens reply;
      bool found = false;
      ASSERT_TRUE(st->LoadReply(id, 5, &reply, &found).ok());
      ASSERT_TRUE(found) << "episode " << id;
      ASSERT_EQ(reply.trace.short_unit_ids.size(), 1u);
      EXPECT_EQ(reply.trace.short_unit_ids[0], id);
    }
  }
  EXPECT_EQ(seen, 12);
}

TEST_F(Reshard, RefusesACorruptSourceAndWritesNothing) {
  std::ofstream(Store(dir_ + "/old", 1, 2), std::ios::trunc) << "this is not a sqlite database, just some bytes....";
  std::string log;
  EXPECT_EQ(RunReshard({"--from", dir_ + "/old", "--from-shards", "2", "--to", dir_ + "/new", "--shards", "3"}, dir_, &log), 1);
  EXPECT_NE(log.find("CORRUPT_DATA"), std::string::npos) << log;
  EXPECT_NE(::access(Store(dir_ + "/new", 0, 3).c_str(), F_OK), 0);
}

TEST_F(Reshard, RefusesATargetThatAlreadyHasStores) {
  std::string log;
  ASSERT_EQ(RunReshard({"--from", dir_ + "/old", "--from-shards", "2", "--to", dir_ + "/new", "--shards", "1"}, dir_, &log), 0)
      << log;
  EXPECT_EQ(RunReshard({"--from", dir_ + "/old", "--from-shards", "2", "--to", dir_ + "/new", "--shards", "1"}, dir_, &log), 1);
  EXPECT_NE(log.find("already exists"), std::string::npos) << log;
}

}  // namespace
}  // namespace lamem::memory

// VaultStore: bit-exact persistence, merge-aware unit diffs, and refusal of
// foreign or corrupt files.
#include "services/memory/vault_store.h"

#include <gtest/gtest.h>
#include <sqlite3.h>

#include <cstdio>
#include <fstream>

#include "common/subprocess.h"

namespace lamem::memory {
namespace {

StoredEpisode MakeEpisode(int64_t id, int steps, uint32_t capacity) {
  Vault s(capacity, 2, 4), l(capacity, 3, 4);
  for (int t = 0; t < steps; ++t) {
    std::vector<float> v(2 * 4), w(3 * 4);
    for (size_t i = 0; i < v.size(); ++i) v[i] = 0.1f * t + 0.013f * static_cast<float>(i * i) - 0.3f;
    for (size_t i = 0; i < w.size(); ++i) w[i] = (t % 3 == 0 ? 1.f : -1.f) / (1.f + static_cast<float>(i + t));
    EXPECT_TRUE(s.AppendMeanKey(t, v.data()).ok());
    EXPECT_TRUE(l.AppendMeanKey(t, w.data()).ok());
  }
  StoredEpisode e;
  e.episode_id = id;
  e.open = true;
  e.last_written_step = steps - 1;
  e.seed = 99;
  e.instruction = "stack the blocks";
  e.short_vault = s.Export();
  e.long_vault = l.Export();
  return e;
}

void ExpectSameSnapshot(const VaultSnapshot& a, const VaultSnapshot& b) {
  EXPECT_EQ(a.capacity, b.capacity);
  EXPECT_EQ(a.next_unit_id, b.next_unit_id);
  EXPECT_EQ(a.appended, b.appended);
  EXPECT_EQ(a.merges, b.merges);
  ASSERT_EQ(a.units.size(), b.units.size());
  for (size_t i = 0; i < a.units.size(); ++i) {
    EXPECT_EQ(a.units[i].unit_id, b.units[i].unit_id);
    EXPECT_EQ(a.units[i].first_step, b.units[i].first_step);
    EXPECT_EQ(a.units[i].last_step, b.units[i].last_step);
    EXPECT_EQ(a.units[i].merged_count, b.units[i].merged_count);
    EXPECT_EQ(a.units[i].key, b.units[i].key);      // bit-exact floats
    EXPECT_EQ(a.units[i].value, b.units[i].value);
  }
}

int CountUnits(const std::string& path) {
  sqlite3* db;
  sqlite3_open(path.c_str(), &db);
  sqlite3_stmt* s;
  sqlite3_prepare_v2(db, "SELECT count(*) FROM units", -1, &s, nullptr);
  sqlite3_step(s);
  int n = sqlite3_column_int(s, 0);
  sqlite3_finalize(s);
  sqlite3_close(db);
  return n;
}

TEST(VaultStore, RoundTripIsBitExactAcrossReopen) {
  const std::string path = MakeTempDir("lamem-store") + "/vaults.db";
  StoredEpisode e = MakeEpisode(7, 10, 4);  // 10 steps, capacity 4: merges happened
  ASSERT_GT(e.short_vault.merges, 0u);
  {
    std::unique_ptr<VaultStore> st;
    ASSERT_TRUE(VaultStore::Open(path, false, &st).ok());
    ASSERT_TRUE(st->SaveEpisode(e).ok());
  }
  std::unique_ptr<VaultStore> st;
  ASSERT_TRUE(VaultStore::Open(path, false, &st).ok());
  StoredEpisode back;
  ASSERT_TRUE(st->LoadEpisode(7, &back).ok());
  EXPECT_EQ(back.last_written_step, 9);
  EXPECT_EQ(back.instruction, e.instruction);
  EXPECT_EQ(back.seed, 99);
  ExpectSameSnapshot(back.short_vault, e.short_vault);
  ExpectSameSnapshot(back.long_vault, e.long_vault);
  EXPECT_EQ(st->LoadEpisode(8, &back).code(), ErrorCode::kUnknownEpisode);
}

TEST(VaultStore, IncrementalSavesDeleteMergedUnits) {
  const std::string path = MakeTempDir("lamem-store") + "/vaults.db";
  std::unique_ptr<VaultStore> st;
  ASSERT_TRUE(VaultStore::Open(path, false, &st).ok());
  for (int steps = 1; steps <= 12; ++steps) ASSERT_TRUE(st->SaveEpisode(MakeEpisode(3, steps, 4)).ok());
  // Both vaults at capacity: exactly 4 + 4 units on disk, no merged-away leftovers.
  EXPECT_EQ(CountUnits(path), 8);
  StoredEpisode back;
  ASSERT_TRUE(st->LoadEpisode(3, &back).ok());
  ExpectSameSnapshot(back.short_vault, MakeEpisode(3, 12, 4).short_vault);
  ASSERT_TRUE(st->EraseEpisode(3).ok());
  EXPECT_EQ(CountUnits(path), 0);
}

TEST(VaultStore, ReplyRoundTrip) {
  const std::string path = MakeTempDir("lamem-store") + "/vaults.db";
  std::unique_ptr<VaultStore> st;
  ASSERT_TRUE(VaultStore::Open(path, false, &st).ok());
  msg::MemoryTokens m;
  m.episode_id = 5;
  m.step = 3;
  m.memory_short = Tensor::Zeros(DType::kF32, {8, 4});
  m.memory_short.f32()[3] = 1.25f;
  m.memory_long = Tensor::Zeros(DType::kF32, {0, 4});
  m.trace.short_unit_ids = {0, 2};
  m.trace.short_scores = {0.5f, 0.25f};
  m.trace.short_vault_size = 3;
  Tensor unit = Tensor::Zeros(DType::kF32, {2, 4});
  unit.f32()[5] = -0.5f;
  ASSERT_TRUE(st->SaveReply(m, unit).ok());
  msg::MemoryTokens back;
  Tensor unit_back;
  bool found = false;
  ASSERT_TRUE(st->LoadReply(5, 3, &back, &found, &unit_back).ok());
  ASSERT_TRUE(found);
  EXPECT_TRUE(back == m);
  EXPECT_TRUE(unit_back == unit);
  ASSERT_TRUE(st->LoadReply(5, 4, &back, &found).ok());
  EXPECT_FALSE(found);
}

TEST(VaultStore, RefusesForeignAndCorruptFiles) {
  const std::string dir = MakeTempDir("lamem-store");
  {  // a text file
    std::ofstream(dir + "/garbage.db") << "this is not a database, just some bytes that go on and on for a while";
    std::unique_ptr<VaultStore> st;
    Status s = VaultStore::Open(dir + "/garbage.db", false, &st);
    EXPECT_EQ(s.code(), ErrorCode::kCorruptData) << s.ToString();
  }
  {  // a real SQLite database of someone else's
    sqlite3* db;
    sqlite3_open((dir + "/foreign.db").c_str(), &db);
    sqlite3_exec(db, "CREATE TABLE customers(id INTEGER, name TEXT)", nullptr, nullptr, nullptr);
    sqlite3_close(db);
    std::ifstream before_f(dir + "/foreign.db", std::ios::binary);
    std::string before((std::istreambuf_iterator<char>(before_f)), std::istreambuf_iterator<char>());
    std::unique_ptr<VaultStore> st;
    Status s = VaultStore::Open(dir + "/foreign.db", false, &st);
    EXPECT_EQ(s.code(), ErrorCode::kCorruptData) << s.ToString();
    EXPECT_NE(s.message().find("not a lamem vault store"), std::string::npos);
    std::ifstream after_f(dir + "/foreign.db", std::ios::binary);
    std::string after((std::istreambuf_iterator<char>(after_f)), std::istreambuf_iterator<char>());
    EXPECT_EQ(before, after) << "refusing a foreign file must not modify it";
  }
  {  // our schema, another format version
    sqlite3* db;
    sqlite3_open((dir + "/future.db").c_str(), &db);
    sqlite3_exec(db, "CREATE TABLE meta(key TEXT PRIMARY KEY, value TEXT NOT NULL);"
                     "INSERT INTO meta VALUES('format','lamem-vault-store'),('version','9')", nullptr, nullptr, nullptr);
    sqlite3_close(db);
    std::unique_ptr<VaultStore> st;
    EXPECT_EQ(VaultStore::Open(dir + "/future.db", false, &st).code(), ErrorCode::kCorruptData);
  }
  {  // a unit record overwritten with junk
    const std::string path = dir + "/junk.db";
    {
      std::unique_ptr<VaultStore> st;
      ASSERT_TRUE(VaultStore::Open(path, false, &st).ok());
      ASSERT_TRUE(st->SaveEpisode(MakeEpisode(1, 3, 4)).ok());
    }
    sqlite3* db;
    sqlite3_open(path.c_str(), &db);
    sqlite3_exec(db, "UPDATE units SET record = x'ffffffff' WHERE unit_id = 1", nullptr, nullptr, nullptr);
    sqlite3_close(db);
    std::unique_ptr<VaultStore> st;
    ASSERT_TRUE(VaultStore::Open(path, false, &st).ok());
    StoredEpisode e;
    Status s = st->LoadEpisode(1, &e);
    EXPECT_EQ(s.code(), ErrorCode::kCorruptData) << s.ToString();
    EXPECT_NE(s.message().find("unit 1"), std::string::npos) << s.message();
  }
}

}  // namespace
}  // namespace lamem::memory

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
  {  // a version 1 store (no checksums): refused, saying so, and left as it was
    sqlite3* db;
    sqlite3_open((dir + "/v1.db").c_str(), &db);
    sqlite3_exec(db, "CREATE TABLE meta(key TEXT PRIMARY KEY, value TEXT NOT NULL);"
                     "INSERT INTO meta VALUES('format','lamem-vault-store'),('version','1')", nullptr, nullptr, nullptr);
    sqlite3_close(db);
    std::unique_ptr<VaultStore> st;
    Status s = VaultStore::Open(dir + "/v1.db", false, &st);
    EXPECT_EQ(s.code(), ErrorCode::kCorruptData);
    EXPECT_NE(s.message().find("version 1, written before stored records carried checksums"), std::string::npos)
        << s.message();
  }
}

// Rewrites one byte of a row's record in place (same length: protobuf still parses).
void FlipRecordByte(const std::string& path, const char* table, const char* where, size_t offset) {
  sqlite3* db;
  ASSERT_EQ(sqlite3_open(path.c_str(), &db), SQLITE_OK);
  const std::string sel = std::string("SELECT record FROM ") + table + " WHERE " + where;
  sqlite3_stmt* q;
  ASSERT_EQ(sqlite3_prepare_v2(db, sel.c_str(), -1, &q, nullptr), SQLITE_OK);
  ASSERT_EQ(sqlite3_step(q), SQLITE_ROW) << sel;
  std::string blob(static_cast<const char*>(sqlite3_column_blob(q, 0)), sqlite3_column_bytes(q, 0));
  sqlite3_finalize(q);
  ASSERT_LT(offset, blob.size());
  blob[offset] = static_cast<char>(blob[offset] ^ 0x10);
  const std::string upd = std::string("UPDATE ") + table + " SET record = ? WHERE " + where;
  ASSERT_EQ(sqlite3_prepare_v2(db, upd.c_str(), -1, &q, nullptr), SQLITE_OK);
  sqlite3_bind_blob(q, 1, blob.data(), static_cast<int>(blob.size()), SQLITE_TRANSIENT);
  ASSERT_EQ(sqlite3_step(q), SQLITE_DONE);
  sqlite3_finalize(q);
  sqlite3_close(db);
}

TEST(VaultStore, ChecksumsCatchAFlippedBitInOneEpisodeOnly) {
  const std::string path = MakeTempDir("lamem-store") + "/vaults.db";
  {
    std::unique_ptr<VaultStore> st;
    ASSERT_TRUE(VaultStore::Open(path, false, &st).ok());
    ASSERT_TRUE(st->SaveEpisode(MakeEpisode(1, 3, 4)).ok());
    ASSERT_TRUE(st->SaveEpisode(MakeEpisode(2, 3, 4)).ok());
    msg::MemoryTokens m;
    m.episode_id = 2;
    m.step = 2;
    m.memory_short = Tensor::Zeros(DType::kF32, {2, 4});
    m.memory_long = Tensor::Zeros(DType::kF32, {2, 4});
    ASSERT_TRUE(st->SaveReply(m, Tensor::Zeros(DType::kF32, {2, 4})).ok());
  }
  // A float of episode 1's short unit 1 (its value bytes end the record): decodes fine, wrong number.
  FlipRecordByte(path, "units", "episode_id=1 AND vault=0 AND unit_id=1", 30);
  std::unique_ptr<VaultStore> st;
  ASSERT_TRUE(VaultStore::Open(path, false, &st).ok());
  StoredEpisode e;
  Status s = st->LoadEpisode(1, &e);
  EXPECT_EQ(s.code(), ErrorCode::kCorruptData) << s.ToString();
  EXPECT_NE(s.message().find("short unit 1: unit record fails its checksum"), std::string::npos) << s.message();
  EXPECT_TRUE(st->LoadEpisode(2, &e).ok());  // the other episode is intact
  std::vector<StoredEpisode> all;
  EXPECT_EQ(st->LoadAll(&all).code(), ErrorCode::kCorruptData);
  // The episode header and the stored reply are checked as well.
  st.reset();
  FlipRecordByte(path, "episodes", "episode_id=2", 3);
  FlipRecordByte(path, "replies", "episode_id=2", 20);
  ASSERT_TRUE(VaultStore::Open(path, false, &st).ok());
  s = st->LoadEpisode(2, &e);
  EXPECT_EQ(s.code(), ErrorCode::kCorruptData) << s.ToString();
  EXPECT_NE(s.message().find("episode record fails its checksum"), std::string::npos) << s.message();
  msg::MemoryTokens back;
  bool found = false;
  s = st->LoadReply(2, 2, &back, &found);
  EXPECT_EQ(s.code(), ErrorCode::kCorruptData) << s.ToString();
  EXPECT_NE(s.message().find("reply of episode 2 step 2 fails its checksum"), std::string::npos) << s.message();
}

std::string ReadAll(const std::string& path) {
  std::ifstream f(path, std::ios::binary);
  return std::string((std::istreambuf_iterator<char>(f)), std::istreambuf_iterator<char>());
}
void WriteAll(const std::string& path, const std::string& b) { std::ofstream(path, std::ios::binary) << b; }

TEST(VaultStore, AStoreBehindItsCommitLogIsDataLost) {
  const std::string dir = MakeTempDir("lamem-store");
  const std::string path = dir + "/vaults.db";
  {
    std::unique_ptr<VaultStore> st;
    ASSERT_TRUE(VaultStore::Open(path, false, &st).ok());
    ASSERT_TRUE(st->SaveEpisode(MakeEpisode(1, 3, 4)).ok());
  }  // closed: checkpointed into the .db, no -wal left
  const std::string old_db = ReadAll(path);  // episode 1 at step 2, no episode 2
  {
    std::unique_ptr<VaultStore> st;
    ASSERT_TRUE(VaultStore::Open(path, false, &st).ok());
    ASSERT_TRUE(st->SaveEpisode(MakeEpisode(1, 7, 4)).ok());
    ASSERT_TRUE(st->SaveEpisode(MakeEpisode(2, 2, 4)).ok());
    ASSERT_TRUE(st->SaveEpisode(MakeEpisode(3, 2, 4)).ok());
    ASSERT_TRUE(st->EraseEpisode(3).ok());  // an erase is not a loss
  }
  WriteAll(path, old_db);  // the store rolled back under its commit log
  for (int pass = 0; pass < 2; ++pass) {  // read-only, then read-write (which compacts the log), then again
    std::unique_ptr<VaultStore> st;
    ASSERT_TRUE((pass == 0 ? VaultStore::OpenReadOnly(path, &st) : VaultStore::Open(path, false, &st)).ok());
    StoredEpisode e;
    Status s = st->LoadEpisode(1, &e);
    EXPECT_EQ(s.code(), ErrorCode::kDataLost) << s.ToString();
    EXPECT_NE(s.message().find("its vaults hold steps up to 2 but step 6's writes were committed"), std::string::npos)
        << s.message();
    EXPECT_EQ(st->MissingEpisodes(), std::vector<int64_t>{2});
    s = st->LoadEpisode(2, &e);
    EXPECT_EQ(s.code(), ErrorCode::kDataLost) << s.ToString();
    EXPECT_EQ(st->LoadEpisode(3, &e).code(), ErrorCode::kUnknownEpisode);
  }
  std::unique_ptr<VaultStore> st;
  ASSERT_TRUE(VaultStore::Open(path, false, &st).ok());
  StoredEpisode e;
  EXPECT_EQ(st->LoadEpisode(1, &e).code(), ErrorCode::kDataLost) << "a loss stays reported across reopens";
  // A reset (a save at step -1, as MemoryService does) is a legitimate step back.
  StoredEpisode fresh = MakeEpisode(1, 0, 4);
  ASSERT_TRUE(st->SaveEpisode(fresh).ok());
  EXPECT_TRUE(st->LoadEpisode(1, &e).ok());
}

TEST(VaultStore, ATornOrDamagedCommitLogIsReadUpToTheDamage) {
  const std::string dir = MakeTempDir("lamem-store");
  const std::string path = dir + "/vaults.db";
  {
    std::unique_ptr<VaultStore> st;
    ASSERT_TRUE(VaultStore::Open(path, false, &st).ok());
    ASSERT_TRUE(st->SaveEpisode(MakeEpisode(1, 3, 4)).ok());
  }
  std::string log = ReadAll(path + ".commits");
  ASSERT_EQ(log.size() % 24, 0u);
  WriteAll(path + ".commits", log + std::string(10, '\x07'));  // a torn append: ignored
  {
    std::unique_ptr<VaultStore> st;
    ASSERT_TRUE(VaultStore::OpenReadOnly(path, &st).ok());
    EXPECT_TRUE(st->commit_log_note().empty()) << st->commit_log_note();
    StoredEpisode e;
    EXPECT_TRUE(st->LoadEpisode(1, &e).ok());
  }
  log[5] ^= 0x01;  // a flipped bit in the first record
  WriteAll(path + ".commits", log);
  std::unique_ptr<VaultStore> st;
  ASSERT_TRUE(VaultStore::OpenReadOnly(path, &st).ok());
  EXPECT_NE(st->commit_log_note().find("fails its checksum"), std::string::npos) << st->commit_log_note();
}

TEST(VaultStore, ReadOnlyOpenChangesNoFile) {
  const std::string dir = MakeTempDir("lamem-store");
  const std::string path = dir + "/vaults.db";
  std::unique_ptr<VaultStore> writer;
  ASSERT_TRUE(VaultStore::Open(path, false, &writer).ok());
  ASSERT_TRUE(writer->SaveEpisode(MakeEpisode(1, 3, 4)).ok());  // kept open: its commits sit in the -wal
  const std::string db = ReadAll(path), wal = ReadAll(path + "-wal"), log = ReadAll(path + ".commits");
  ASSERT_FALSE(wal.empty());
  {
    std::unique_ptr<VaultStore> st;
    ASSERT_TRUE(VaultStore::OpenReadOnly(path, &st).ok());
    StoredEpisode e;
    ASSERT_TRUE(st->LoadEpisode(1, &e).ok());
    EXPECT_EQ(e.last_written_step, 2);
  }
  EXPECT_EQ(ReadAll(path), db);
  EXPECT_EQ(ReadAll(path + "-wal"), wal);
  EXPECT_EQ(ReadAll(path + ".commits"), log);
}

}  // namespace
}  // namespace lamem::memory

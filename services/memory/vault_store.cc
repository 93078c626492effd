#include "services/memory/vault_store.h"

#include <sys/stat.h>

#include <cstdio>
#include <cstring>
#include <initializer_list>

#include "common/crc32c.h"

#include "vault_store.pb.h"  // generated into the build tree

namespace lamem::memory {
namespace {

constexpr const char* kFormat = "lamem-vault-store";
constexpr const char* kVersion = "2";

// CRC32C of a row: its key columns (little-endian) then its record bytes.
uint32_t RowCrc(int64_t id, const std::string& record, std::initializer_list<int32_t> more = {}) {
  uint32_t c = Crc32c(&id, sizeof id);
  for (int32_t k : more) c = Crc32c(&k, sizeof k, c);
  return Crc32c(record, c);
}

std::string Hex(uint32_t v) {
  char b[16];
  std::snprintf(b, sizeof b, "0x%08x", v);
  return b;
}

std::string FloatBytes(const std::vector<float>& v) {
  return std::string(reinterpret_cast<const char*>(v.data()), v.size() * sizeof(float));
}
bool BytesToFloats(const std::string& b, size_t n, std::vector<float>* out) {
  if (b.size() != n * sizeof(float)) return false;
  out->resize(n);
  std::memcpy(out->data(), b.data(), b.size());
  return true;
}

// RAII prepared statement.
class Stmt {
 public:
  Stmt(sqlite3* db, const char* sql) { rc_ = sqlite3_prepare_v2(db, sql, -1, &s_, nullptr); }
  ~Stmt() { sqlite3_finalize(s_); }
  int rc() const { return rc_; }
  sqlite3_stmt* get() { return s_; }
  void Int64(int i, int64_t v) { sqlite3_bind_int64(s_, i, v); }
  uint32_t ColumnCrc(int i) { return static_cast<uint32_t>(sqlite3_column_int64(s_, i)); }
  void Blob(int i, const std::string& b) { sqlite3_bind_blob(s_, i, b.data(), static_cast<int>(b.size()), SQLITE_TRANSIENT); }
  std::string ColumnBlob(int i) {
    const void* p = sqlite3_column_blob(s_, i);
    return std::string(static_cast<const char*>(p ? p : ""), static_cast<size_t>(sqlite3_column_bytes(s_, i)));
  }

 private:
  sqlite3_stmt* s_ = nullptr;
  int rc_;
};

void ToHeader(const VaultSnapshot& s, store::VaultHeader* h) {
  h->set_capacity(s.capacity);
  h->set_rows(s.rows);
  h->set_dim(s.dim);
  h->set_next_unit_id(s.next_unit_id);
  h->set_appended(s.appended);
  h->set_merges(s.merges);
  for (const auto& u : s.units) h->add_unit_ids(u.unit_id);
}

void ToTensorRecord(const Tensor& t, store::TensorRecord* r) {
  r->set_dtype(static_cast<uint32_t>(t.dtype));
  for (uint32_t d : t.shape) r->add_shape(d);
  r->set_data(std::string(reinterpret_cast<const char*>(t.data.data()), t.data.size()));
}
Tensor FromTensorRecord(const store::TensorRecord& r) {
  Tensor t;
  t.dtype = static_cast<DType>(r.dtype());
  t.shape.assign(r.shape().begin(), r.shape().end());
  t.data.assign(r.data().begin(), r.data().end());
  return t;
}

}  // namespace

Status VaultStore::Check(int rc, const char* what) {
  if (rc == SQLITE_OK || rc == SQLITE_DONE || rc == SQLITE_ROW) return Status::Ok();
  ErrorCode code = (rc == SQLITE_CORRUPT || rc == SQLITE_NOTADB) ? ErrorCode::kCorruptData : ErrorCode::kInternal;
  return {code, std::string("vault store: ") + what + ": " + sqlite3_errmsg(db_)};
}

Status VaultStore::Exec(const char* sql) {
  char* err = nullptr;
  int rc = sqlite3_exec(db_, sql, nullptr, nullptr, &err);
  std::string msg = err ? err : "";
  sqlite3_free(err);
  if (rc == SQLITE_OK) return Status::Ok();
  ErrorCode code = (rc == SQLITE_CORRUPT || rc == SQLITE_NOTADB) ? ErrorCode::kCorruptData : ErrorCode::kInternal;
  return {code, "vault store: " + msg + " (in: " + std::string(sql).substr(0, 60) + ")"};
}

Status VaultStore::Open(const std::string& path, bool full_sync, std::unique_ptr<VaultStore>* out) {
  return OpenImpl(path, full_sync, false, out);
}

Status VaultStore::OpenReadOnly(const std::string& path, std::unique_ptr<VaultStore>* out) {
  return OpenImpl(path, false, true, out);
}

Status VaultStore::OpenImpl(const std::string& path, bool full_sync, bool read_only,
                            std::unique_ptr<VaultStore>* out) {
  sqlite3* db = nullptr;
  const int flags = (read_only ? SQLITE_OPEN_READONLY : SQLITE_OPEN_READWRITE | SQLITE_OPEN_CREATE) |
                    SQLITE_OPEN_NOMUTEX;
  int rc = sqlite3_open_v2(path.c_str(), &db, flags, nullptr);
  if (rc != SQLITE_OK) {
    std::string m = db ? sqlite3_errmsg(db) : "out of memory";
    sqlite3_close(db);
    return {ErrorCode::kUnavailable, "vault store: cannot open " + path + ": " + m};
  }
  std::unique_ptr<VaultStore> s(new VaultStore(db, path));
  sqlite3_busy_timeout(db, 2000);
  // Reading the schema is the first access: a foreign or corrupt file fails
  // here, before anything (the WAL switch included) writes to it.
  bool has_meta = false;
  {
    Stmt q(db, "SELECT name FROM sqlite_master WHERE type='table'");
    LAMEM_RETURN_IF_ERROR(s->Check(q.rc(), "schema"));
    for (int r; (r = sqlite3_step(q.get())) == SQLITE_ROW;) {
      const std::string name = reinterpret_cast<const char*>(sqlite3_column_text(q.get(), 0));
      if (name == "meta") has_meta = true;
      if (name != "meta" && name != "episodes" && name != "units" && name != "replies") {
        return {ErrorCode::kCorruptData, "vault store: " + path + " is not a lamem vault store (foreign tables)"};
      }
    }
  }
  if (has_meta) {  // the format is checked before anything is written
    Stmt q(db, "SELECT key, value FROM meta");
    LAMEM_RETURN_IF_ERROR(s->Check(q.rc(), "meta"));
    std::map<std::string, std::string> meta;
    while (sqlite3_step(q.get()) == SQLITE_ROW) {
      meta[reinterpret_cast<const char*>(sqlite3_column_text(q.get(), 0))] =
          reinterpret_cast<const char*>(sqlite3_column_text(q.get(), 1));
    }
    if (meta["format"] == kFormat && meta["version"] == "1") {
      return {ErrorCode::kCorruptData,
              "vault store: " + path + " is format version 1, written before stored records carried checksums; this "
              "build reads version " + kVersion + " only and converts nothing: finish its episodes with the build "
              "that wrote it, or move it aside (docs/OPERATIONS.md \"Recover\")"};
    }
    if (!meta.empty() && (meta["format"] != kFormat || meta["version"] != kVersion)) {
      return {ErrorCode::kCorruptData, "vault store: " + path + " has format '" + meta["format"] + "' version '" +
                                           meta["version"] + "', expected " + kFormat + " " + kVersion};
    }
  } else if (read_only) {
    // No tables at all next to a commit log: every commit lived in a -wal that
    // is gone. Empty stand-in tables (TEMP: the file stays untouched) let the
    // commit log report each lost episode.
    struct stat log_st;
    if (::stat((path + ".commits").c_str(), &log_st) != 0 || log_st.st_size == 0) {
      return {ErrorCode::kCorruptData, "vault store: " + path + " is not a lamem vault store (no meta table)"};
    }
    LAMEM_RETURN_IF_ERROR(s->Exec(
        "CREATE TEMP TABLE episodes(episode_id INTEGER PRIMARY KEY, record BLOB NOT NULL, crc INTEGER NOT NULL);"
        "CREATE TEMP TABLE units(episode_id INTEGER NOT NULL, vault INTEGER NOT NULL, unit_id INTEGER NOT NULL,"
        " record BLOB NOT NULL, crc INTEGER NOT NULL, PRIMARY KEY(episode_id, vault, unit_id));"
        "CREATE TEMP TABLE replies(episode_id INTEGER PRIMARY KEY, step INTEGER NOT NULL, record BLOB NOT NULL,"
        " crc INTEGER NOT NULL);"));
  }
  if (!read_only) {
    LAMEM_RETURN_IF_ERROR(s->Exec("PRAGMA journal_mode=WAL"));
    LAMEM_RETURN_IF_ERROR(s->Exec(full_sync ? "PRAGMA synchronous=FULL" : "PRAGMA synchronous=NORMAL"));
    LAMEM_RETURN_IF_ERROR(s->Exec(
        "CREATE TABLE IF NOT EXISTS meta(key TEXT PRIMARY KEY, value TEXT NOT NULL);"
        "CREATE TABLE IF NOT EXISTS episodes(episode_id INTEGER PRIMARY KEY, record BLOB NOT NULL, crc INTEGER NOT NULL);"
        "CREATE TABLE IF NOT EXISTS units(episode_id INTEGER NOT NULL, vault INTEGER NOT NULL, unit_id INTEGER NOT NULL,"
        " record BLOB NOT NULL, crc INTEGER NOT NULL, PRIMARY KEY(episode_id, vault, unit_id));"
        "CREATE TABLE IF NOT EXISTS replies(episode_id INTEGER PRIMARY KEY, step INTEGER NOT NULL, record BLOB NOT NULL,"
        " crc INTEGER NOT NULL);"));
    if (!has_meta) {
      LAMEM_RETURN_IF_ERROR(s->Exec("INSERT INTO meta VALUES('format','lamem-vault-store'),('version','2')"));
    }
  }
  if (path != ":memory:" && !path.empty()) LAMEM_RETURN_IF_ERROR(s->OpenCommitLog(read_only, full_sync));
  *out = std::move(s);
  return Status::Ok();
}

Status VaultStore::StoredReplyStep(int64_t episode_id, int32_t* step) {
  *step = -1;
  Stmt q(db_, "SELECT step FROM replies WHERE episode_id=?");
  LAMEM_RETURN_IF_ERROR(Check(q.rc(), "reply step"));
  q.Int64(1, episode_id);
  if (sqlite3_step(q.get()) == SQLITE_ROW) *step = sqlite3_column_int(q.get(), 0);
  return Status::Ok();
}

Status VaultStore::OpenCommitLog(bool read_only, bool full_sync) {
  has_log_ = true;
  LAMEM_RETURN_IF_ERROR(log_.Open(path_ + ".commits", read_only, full_sync));
  std::vector<int64_t> ids;
  LAMEM_RETURN_IF_ERROR(ListEpisodes(&ids));
  if (!log_.found() && !ids.empty()) {
    log_note_ = "no commit log " + log_.path() + " next to a store with " + std::to_string(ids.size()) +
                " episode(s): a rollback before now cannot be detected";
  } else if (!log_.damage().empty()) {
    log_note_ = "commit log " + log_.path() + ": " + log_.damage();
  }
  if (read_only) return Status::Ok();
  // Compact: one record pair per episode, the larger of what the log expects
  // and what the store holds (a crash between a commit and its log record
  // leaves the store one commit ahead). An expectation the store does not
  // meet is kept as it is, so the loss is reported again after a restart.
  std::map<int64_t, CommitExpectation> merged = log_.expected();
  for (int64_t id : ids) {
    Stmt q(db_, "SELECT record, crc FROM episodes WHERE episode_id=?");
    q.Int64(1, id);
    if (sqlite3_step(q.get()) != SQLITE_ROW) continue;
    const std::string blob = q.ColumnBlob(0);
    store::EpisodeRecord rec;
    if (static_cast<uint32_t>(sqlite3_column_int64(q.get(), 1)) != RowCrc(id, blob) || !rec.ParseFromString(blob)) {
      continue;  // damaged: LoadEpisode reports it; the log keeps what it knew
    }
    int32_t reply = -1;
    LAMEM_RETURN_IF_ERROR(StoredReplyStep(id, &reply));
    auto it = merged.find(id);
    if (it == merged.end() || it->second.erased) {
      CommitExpectation e;
      e.last_written_step = rec.last_written_step();
      e.reply_step = reply;
      e.open = rec.open();
      merged[id] = e;
    } else if (rec.last_written_step() >= it->second.last_written_step && reply >= it->second.reply_step &&
               (rec.open() == it->second.open || !rec.open())) {
      it->second.last_written_step = rec.last_written_step();
      it->second.reply_step = reply;
      it->second.open = rec.open();
    }
  }
  return log_.Rewrite(merged);
}

std::vector<int64_t> VaultStore::MissingEpisodes() {
  std::vector<int64_t> missing;
  if (!has_log_) return missing;
  std::vector<int64_t> ids;
  if (!ListEpisodes(&ids).ok()) return missing;
  const std::set<int64_t> have(ids.begin(), ids.end());
  for (const auto& [id, e] : log_.expected())
    if (!e.erased && !have.count(id)) missing.push_back(id);
  return missing;
}

VaultStore::~VaultStore() { sqlite3_close(db_); }

Status VaultStore::SaveEpisode(const StoredEpisode& e) {
  store::EpisodeRecord rec;
  rec.set_episode_id(e.episode_id);
  rec.set_open(e.open);
  rec.set_last_written_step(e.last_written_step);
  rec.set_seed(e.seed);
  rec.set_instruction(e.instruction);
  ToHeader(e.short_vault, rec.mutable_short_vault());
  ToHeader(e.long_vault, rec.mutable_long_vault());

  LAMEM_RETURN_IF_ERROR(Exec("BEGIN IMMEDIATE"));
  auto fail = [&](Status s) {
    Exec("ROLLBACK");
    stored_ids_.clear();  // unknown on-disk state: next save re-derives it
    return s;
  };
  for (int v = 0; v < 2; ++v) {
    const VaultSnapshot& snap = v == 0 ? e.short_vault : e.long_vault;
    auto key = std::make_pair(e.episode_id, v);
    auto it = stored_ids_.find(key);
    if (it == stored_ids_.end()) {
      // First save since open: read what is on disk.
      std::set<int32_t> ids;
      Stmt q(db_, "SELECT unit_id FROM units WHERE episode_id=? AND vault=?");
      q.Int64(1, e.episode_id);
      q.Int64(2, v);
      while (sqlite3_step(q.get()) == SQLITE_ROW) ids.insert(sqlite3_column_int(q.get(), 0));
      it = stored_ids_.emplace(key, std::move(ids)).first;
    }
    std::set<int32_t> now;
    for (const auto& u : snap.units) now.insert(u.unit_id);
    for (int32_t id : it->second) {
      if (now.count(id)) continue;
      Stmt d(db_, "DELETE FROM units WHERE episode_id=? AND vault=? AND unit_id=?");
      d.Int64(1, e.episode_id);
      d.Int64(2, v);
      d.Int64(3, id);
      if (Status s = Check(sqlite3_step(d.get()), "delete unit"); !s.ok()) return fail(s);
    }
    for (const auto& u : snap.units) {
      if (it->second.count(u.unit_id)) continue;  // ids name exact content: never rewritten
      store::UnitRecord ur;
      ur.set_unit_id(u.unit_id);
      ur.set_first_step(u.first_step);
      ur.set_last_step(u.last_step);
      ur.set_merged_count(u.merged_count);
      ur.set_key(FloatBytes(u.key));
      ur.set_value(FloatBytes(u.value));
      Stmt ins(db_, "INSERT OR REPLACE INTO units VALUES(?,?,?,?,?)");
      const std::string blob = ur.SerializeAsString();
      ins.Int64(1, e.episode_id);
      ins.Int64(2, v);
      ins.Int64(3, u.unit_id);
      ins.Blob(4, blob);
      ins.Int64(5, RowCrc(e.episode_id, blob, {v, u.unit_id}));
      if (Status s = Check(sqlite3_step(ins.get()), "insert unit"); !s.ok()) return fail(s);
    }
    it->second = std::move(now);
  }
  Stmt up(db_, "INSERT OR REPLACE INTO episodes VALUES(?,?,?)");
  const std::string blob = rec.SerializeAsString();
  up.Int64(1, e.episode_id);
  up.Blob(2, blob);
  up.Int64(3, RowCrc(e.episode_id, blob));
  if (Status s = Check(sqlite3_step(up.get()), "save episode"); !s.ok()) return fail(s);
  if (Status s = Exec("COMMIT"); !s.ok()) return fail(s);
  // Only now is the commit acknowledged (the caller publishes after this returns).
  return has_log_ ? log_.RecordSave(e.episode_id, e.last_written_step, e.open) : Status::Ok();
}

Status VaultStore::LoadEpisode(int64_t episode_id, StoredEpisode* out) {
  Stmt q(db_, "SELECT record, crc FROM episodes WHERE episode_id=?");
  LAMEM_RETURN_IF_ERROR(Check(q.rc(), "load episode"));
  q.Int64(1, episode_id);
  const std::string ep_where = "vault store: episode " + std::to_string(episode_id);
  const auto exp_it = has_log_ ? log_.expected().find(episode_id) : log_.expected().end();
  const bool expected = exp_it != log_.expected().end() && !exp_it->second.erased;
  if (sqlite3_step(q.get()) != SQLITE_ROW) {
    if (expected) {
      return {ErrorCode::kDataLost, ep_where + ": missing from the store, but its commits up to step " +
                                        std::to_string(exp_it->second.last_written_step) +
                                        " were acknowledged (" + log_.path() + "): the store was rolled back"};
    }
    return {ErrorCode::kUnknownEpisode, "vault store: no episode " + std::to_string(episode_id)};
  }
  const std::string ep_blob = q.ColumnBlob(0);
  if (const uint32_t want = q.ColumnCrc(1), got = RowCrc(episode_id, ep_blob); want != got) {
    return {ErrorCode::kCorruptData, ep_where + ": episode record fails its checksum (stored " + Hex(want) +
                                         ", computed " + Hex(got) + ")"};
  }
  store::EpisodeRecord rec;
  if (!rec.ParseFromString(ep_blob) || rec.episode_id() != episode_id) {
    return {ErrorCode::kCorruptData, ep_where + ": record does not decode"};
  }
  out->episode_id = episode_id;
  out->open = rec.open();
  out->last_written_step = rec.last_written_step();
  out->seed = rec.seed();
  out->instruction = rec.instruction();
  for (int v = 0; v < 2; ++v) {
    const store::VaultHeader& h = v == 0 ? rec.short_vault() : rec.long_vault();
    VaultSnapshot& snap = v == 0 ? out->short_vault : out->long_vault;
    snap = VaultSnapshot{};
    snap.capacity = h.capacity();
    snap.rows = h.rows();
    snap.dim = h.dim();
    snap.next_unit_id = h.next_unit_id();
    snap.appended = h.appended();
    snap.merges = h.merges();
    for (int32_t id : h.unit_ids()) {
      Stmt u(db_, "SELECT record, crc FROM units WHERE episode_id=? AND vault=? AND unit_id=?");
      u.Int64(1, episode_id);
      u.Int64(2, v);
      u.Int64(3, id);
      const std::string where =
          "vault store: episode " + std::to_string(episode_id) + (v ? " long" : " short") + " unit " + std::to_string(id);
      if (sqlite3_step(u.get()) != SQLITE_ROW) return {ErrorCode::kCorruptData, where + ": missing"};
      const std::string blob = u.ColumnBlob(0);
      if (const uint32_t want = u.ColumnCrc(1), got = RowCrc(episode_id, blob, {v, id}); want != got) {
        return {ErrorCode::kCorruptData,
                where + ": unit record fails its checksum (stored " + Hex(want) + ", computed " + Hex(got) + ")"};
      }
      store::UnitRecord ur;
      VaultUnit unit;
      if (!ur.ParseFromString(blob) || ur.unit_id() != id ||
          !BytesToFloats(ur.key(), snap.dim, &unit.key) ||
          !BytesToFloats(ur.value(), size_t{snap.rows} * snap.dim, &unit.value)) {
        return {ErrorCode::kCorruptData, where + ": record does not decode or has the wrong size"};
      }
      unit.unit_id = id;
      unit.first_step = ur.first_step();
      unit.last_step = ur.last_step();
      unit.merged_count = ur.merged_count();
      snap.units.push_back(std::move(unit));
    }
    stored_ids_[{episode_id, v}] = std::set<int32_t>(h.unit_ids().begin(), h.unit_ids().end());
  }
  if (expected) {  // rollback: the store is behind what was acknowledged
    const CommitExpectation& x = exp_it->second;
    int32_t reply = -1;
    LAMEM_RETURN_IF_ERROR(StoredReplyStep(episode_id, &reply));
    std::string lost;
    if (out->last_written_step < x.last_written_step) {
      lost = "its vaults hold steps up to " + std::to_string(out->last_written_step) + " but step " +
             std::to_string(x.last_written_step) + "'s writes were committed and acknowledged";
    } else if (reply < x.reply_step) {
      lost = "its stored reply is of step " + std::to_string(reply) + " but step " + std::to_string(x.reply_step) +
             "'s reply was committed and sent";
    } else if (out->open && !x.open) {
      lost = "it is open but its end was committed";
    }
    if (!lost.empty()) {
      return {ErrorCode::kDataLost, ep_where + ": " + lost + " (" + log_.path() +
                                        "): the store was rolled back, e.g. its -wal lost or truncated"};
    }
  }
  return Status::Ok();
}

Status VaultStore::ListEpisodes(std::vector<int64_t>* ids) {
  ids->clear();
  Stmt q(db_, "SELECT episode_id FROM episodes ORDER BY episode_id");
  LAMEM_RETURN_IF_ERROR(Check(q.rc(), "list episodes"));
  while (sqlite3_step(q.get()) == SQLITE_ROW) ids->push_back(sqlite3_column_int64(q.get(), 0));
  return Status::Ok();
}

Status VaultStore::LoadAll(std::vector<StoredEpisode>* out) {
  std::vector<int64_t> ids;
  LAMEM_RETURN_IF_ERROR(ListEpisodes(&ids));
  out->clear();
  for (int64_t id : ids) {
    StoredEpisode e;
    LAMEM_RETURN_IF_ERROR(LoadEpisode(id, &e));
    out->push_back(std::move(e));
  }
  return Status::Ok();
}

Status VaultStore::EraseEpisode(int64_t episode_id) {
  LAMEM_RETURN_IF_ERROR(Exec("BEGIN IMMEDIATE"));
  for (const char* sql : {"DELETE FROM units WHERE episode_id=?", "DELETE FROM episodes WHERE episode_id=?",
                          "DELETE FROM replies WHERE episode_id=?"}) {
    Stmt d(db_, sql);
    d.Int64(1, episode_id);
    if (Status s = Check(sqlite3_step(d.get()), "erase episode"); !s.ok()) {
      Exec("ROLLBACK");
      return s;
    }
  }
  stored_ids_.erase({episode_id, 0});
  stored_ids_.erase({episode_id, 1});
  LAMEM_RETURN_IF_ERROR(Exec("COMMIT"));
  return has_log_ ? log_.RecordErase(episode_id) : Status::Ok();
}

Status VaultStore::SaveReply(const msg::MemoryTokens& m, const Tensor& short_unit) {
  store::ReplyRecord r;
  r.set_episode_id(m.episode_id);
  r.set_step(m.step);
  r.set_stamp_ns(m.stamp_ns);
  ToTensorRecord(m.memory_short, r.mutable_memory_short());
  ToTensorRecord(m.memory_long, r.mutable_memory_long());
  for (int32_t id : m.trace.short_unit_ids) r.add_short_unit_ids(id);
  for (float s : m.trace.short_scores) r.add_short_scores(s);
  for (int32_t id : m.trace.long_unit_ids) r.add_long_unit_ids(id);
  for (float s : m.trace.long_scores) r.add_long_scores(s);
  r.set_short_vault_size(m.trace.short_vault_size);
  r.set_long_vault_size(m.trace.long_vault_size);
  ToTensorRecord(short_unit, r.mutable_short_unit());
  Stmt ins(db_, "INSERT OR REPLACE INTO replies VALUES(?,?,?,?)");
  LAMEM_RETURN_IF_ERROR(Check(ins.rc(), "save reply"));
  const std::string blob = r.SerializeAsString();
  ins.Int64(1, m.episode_id);
  ins.Int64(2, m.step);
  ins.Blob(3, blob);
  ins.Int64(4, RowCrc(m.episode_id, blob, {m.step}));
  LAMEM_RETURN_IF_ERROR(Check(sqlite3_step(ins.get()), "save reply"));
  return has_log_ ? log_.RecordReply(m.episode_id, m.step) : Status::Ok();
}

Status VaultStore::LoadReply(int64_t episode_id, int32_t step, msg::MemoryTokens* out, bool* found,
                             Tensor* short_unit) {
  *found = false;
  Stmt q(db_, "SELECT record, crc FROM replies WHERE episode_id=? AND step=?");
  LAMEM_RETURN_IF_ERROR(Check(q.rc(), "load reply"));
  q.Int64(1, episode_id);
  q.Int64(2, step);
  if (sqlite3_step(q.get()) != SQLITE_ROW) return Status::Ok();
  const std::string blob = q.ColumnBlob(0);
  if (const uint32_t want = q.ColumnCrc(1), got = RowCrc(episode_id, blob, {step}); want != got) {
    return {ErrorCode::kCorruptData, "vault store: reply of episode " + std::to_string(episode_id) + " step " +
                                         std::to_string(step) + " fails its checksum (stored " + Hex(want) +
                                         ", computed " + Hex(got) + ")"};
  }
  store::ReplyRecord r;
  if (!r.ParseFromString(blob)) {
    return {ErrorCode::kCorruptData, "vault store: reply of episode " + std::to_string(episode_id) + " does not decode"};
  }
  out->episode_id = r.episode_id();
  out->step = r.step();
  out->stamp_ns = r.stamp_ns();
  out->memory_short = FromTensorRecord(r.memory_short());
  out->memory_long = FromTensorRecord(r.memory_long());
  out->trace.short_unit_ids.assign(r.short_unit_ids().begin(), r.short_unit_ids().end());
  out->trace.short_scores.assign(r.short_scores().begin(), r.short_scores().end());
  out->trace.long_unit_ids.assign(r.long_unit_ids().begin(), r.long_unit_ids().end());
  out->trace.long_scores.assign(r.long_scores().begin(), r.long_scores().end());
  out->trace.short_vault_size = r.short_vault_size();
  out->trace.long_vault_size = r.long_vault_size();
  if (short_unit) *short_unit = FromTensorRecord(r.short_unit());
  *found = true;
  return Status::Ok();
}

Status VaultStore::ExportEpisode(int64_t episode_id, std::string* snapshot, int32_t* last_written_step) {
  StoredEpisode check;
  LAMEM_RETURN_IF_ERROR(LoadEpisode(episode_id, &check));  // never hand a damaged episode on
  store::EpisodeSnapshot snap;
  snap.set_episode_id(episode_id);
  {
    Stmt q(db_, "SELECT record, crc FROM episodes WHERE episode_id=?");
    LAMEM_RETURN_IF_ERROR(Check(q.rc(), "export episode"));
    q.Int64(1, episode_id);
    if (sqlite3_step(q.get()) != SQLITE_ROW) return {ErrorCode::kUnknownEpisode, "vault store: no episode"};
    snap.mutable_episode()->set_record(q.ColumnBlob(0));
    snap.mutable_episode()->set_crc(q.ColumnCrc(1));
  }
  for (int v = 0; v < 2; ++v) {
    const VaultSnapshot& vault = v == 0 ? check.short_vault : check.long_vault;
    for (const auto& u : vault.units) {  // the units the header names (LoadEpisode found each)
      Stmt q(db_, "SELECT record, crc FROM units WHERE episode_id=? AND vault=? AND unit_id=?");
      q.Int64(1, episode_id);
      q.Int64(2, v);
      q.Int64(3, u.unit_id);
      if (sqlite3_step(q.get()) != SQLITE_ROW) return {ErrorCode::kCorruptData, "vault store: unit vanished"};
      store::StoredRow* r = snap.add_units();
      r->set_record(q.ColumnBlob(0));
      r->set_crc(q.ColumnCrc(1));
      r->set_vault(v);
      r->set_unit_id(u.unit_id);
    }
  }
  {
    Stmt q(db_, "SELECT step, record, crc FROM replies WHERE episode_id=?");
    LAMEM_RETURN_IF_ERROR(Check(q.rc(), "export reply"));
    q.Int64(1, episode_id);
    if (sqlite3_step(q.get()) == SQLITE_ROW) {
      const int32_t step = sqlite3_column_int(q.get(), 0);
      const std::string blob = q.ColumnBlob(1);
      const uint32_t crc = q.ColumnCrc(2);
      if (crc != RowCrc(episode_id, blob, {step})) {
        return {ErrorCode::kCorruptData, "vault store: reply of episode " + std::to_string(episode_id) +
                                             " fails its checksum"};
      }
      snap.mutable_reply()->set_record(blob);
      snap.mutable_reply()->set_crc(crc);
      snap.mutable_reply()->set_step(step);
    }
  }
  *snapshot = snap.SerializeAsString();
  *last_written_step = check.last_written_step;
  return Status::Ok();
}

namespace {

Status CheckRows(const store::EpisodeSnapshot& snap, store::EpisodeRecord* rec) {
  const int64_t id = snap.episode_id();
  const std::string where = "episode snapshot of " + std::to_string(id);
  if (snap.episode().crc() != RowCrc(id, snap.episode().record())) {
    return {ErrorCode::kCorruptData, where + ": episode record fails its checksum"};
  }
  if (!rec->ParseFromString(snap.episode().record()) || rec->episode_id() != id) {
    return {ErrorCode::kCorruptData, where + ": episode record does not decode"};
  }
  for (const auto& u : snap.units()) {
    if (u.crc() != RowCrc(id, u.record(), {u.vault(), u.unit_id()})) {
      return {ErrorCode::kCorruptData, where + ": unit " + std::to_string(u.unit_id()) + " fails its checksum"};
    }
  }
  if (snap.has_reply() && snap.reply().crc() != RowCrc(id, snap.reply().record(), {snap.reply().step()})) {
    return {ErrorCode::kCorruptData, where + ": reply fails its checksum"};
  }
  return Status::Ok();
}

}  // namespace

Status VaultStore::CheckSnapshot(const std::string& snapshot, SnapshotInfo* info) {
  store::EpisodeSnapshot snap;
  if (!snap.ParseFromString(snapshot) || !snap.has_episode()) {
    return {ErrorCode::kCorruptData, "episode snapshot does not decode"};
  }
  store::EpisodeRecord rec;
  LAMEM_RETURN_IF_ERROR(CheckRows(snap, &rec));
  info->episode_id = snap.episode_id();
  info->last_written_step = rec.last_written_step();
  info->reply_step = snap.has_reply() ? snap.reply().step() : -1;
  info->open = rec.open();
  return Status::Ok();
}

Status VaultStore::ImportEpisode(const std::string& snapshot, int64_t* episode_id) {
  store::EpisodeSnapshot snap;
  if (!snap.ParseFromString(snapshot) || !snap.has_episode()) {
    return {ErrorCode::kCorruptData, "episode snapshot does not decode"};
  }
  const int64_t id = snap.episode_id();
  store::EpisodeRecord rec;
  LAMEM_RETURN_IF_ERROR(CheckRows(snap, &rec));  // every row checked before anything is written
  LAMEM_RETURN_IF_ERROR(Exec("BEGIN IMMEDIATE"));
  stored_ids_.erase({id, 0});
  stored_ids_.erase({id, 1});
  auto fail = [&](Status s) {
    Exec("ROLLBACK");
    return s;
  };
  for (const char* sql : {"DELETE FROM units WHERE episode_id=?", "DELETE FROM replies WHERE episode_id=?"}) {
    Stmt d(db_, sql);
    d.Int64(1, id);
    if (Status s = Check(sqlite3_step(d.get()), "import: clear"); !s.ok()) return fail(s);
  }
  for (const auto& u : snap.units()) {
    Stmt ins(db_, "INSERT OR REPLACE INTO units VALUES(?,?,?,?,?)");
    ins.Int64(1, id);
    ins.Int64(2, u.vault());
    ins.Int64(3, u.unit_id());
    ins.Blob(4, u.record());
    ins.Int64(5, u.crc());
    if (Status s = Check(sqlite3_step(ins.get()), "import unit"); !s.ok()) return fail(s);
  }
  if (snap.has_reply()) {
    Stmt ins(db_, "INSERT OR REPLACE INTO replies VALUES(?,?,?,?)");
    ins.Int64(1, id);
    ins.Int64(2, snap.reply().step());
    ins.Blob(3, snap.reply().record());
    ins.Int64(4, snap.reply().crc());
    if (Status s = Check(sqlite3_step(ins.get()), "import reply"); !s.ok()) return fail(s);
  }
  Stmt up(db_, "INSERT OR REPLACE INTO episodes VALUES(?,?,?)");
  up.Int64(1, id);
  up.Blob(2, snap.episode().record());
  up.Int64(3, snap.episode().crc());
  if (Status s = Check(sqlite3_step(up.get()), "import episode"); !s.ok()) return fail(s);
  if (Status s = Exec("COMMIT"); !s.ok()) return fail(s);
  *episode_id = id;
  if (!has_log_) return Status::Ok();
  // The installed state is now what this store committed (it may be lower
  // than a rolled-back expectation: the peer's state replaces it).
  LAMEM_RETURN_IF_ERROR(log_.RecordErase(id));
  LAMEM_RETURN_IF_ERROR(log_.RecordSave(id, rec.last_written_step(), rec.open()));
  return snap.has_reply() ? log_.RecordReply(id, snap.reply().step()) : Status::Ok();
}

}  // namespace lamem::memory

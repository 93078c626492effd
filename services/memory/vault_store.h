// VaultStore: the memory service's durable, inspectable vaults.
//
// One SQLite database (WAL mode) per memory service data directory:
//   meta(key, value)                              format marker and version (2)
//   episodes(episode_id, record, crc)             EpisodeRecord (protobuf): headers of both vaults
//   units(episode_id, vault, unit_id, record, crc) UnitRecord (protobuf): one vault unit
//   replies(episode_id, step, record, crc)        the last MemoryTokens sent per episode (idempotent replay)
// Every row carries crc = CRC32C(its key columns, little-endian, then its
// record bytes), so a flipped byte or a row moved under another key is seen
// on load (LoadEpisode) and on read (LoadReply) as kCorruptData for that one
// episode; SQLite's own checks see neither. Version 1 stores (no checksums)
// are refused with a message saying so: nothing converts them.
// Next to the database, `<path>.commits` (commit_log.h) records how far each
// episode was committed and acknowledged; LoadEpisode reports a store that
// is behind it as kDataLost (a rolled-back `-wal`), and an episode the log
// knows but the store lacks likewise (MissingEpisodes()).
// SaveEpisode() writes one episode's full change in a single transaction:
// units that appeared are inserted, units merged away are deleted, the
// header is replaced. It returns only after the commit, so a unit is durable
// against a crash of the process (synchronous=NORMAL; FULL for power loss)
// before the next step's MemoryTokens go out.
//
// Open() refuses a file that is not a lamem vault store (foreign or corrupt
// database, wrong format marker or version) with kCorruptData; LoadEpisode
// refuses a record that fails its checksum, does not decode or whose size
// disagrees with its header. OpenReadOnly() never writes the database, its
// `-wal` or its commit log (lamem-inspect, the memory service's check
// before SQLite may recover a `-wal`).
// Thread-safety: none; one owner thread (the memory service's worker).
#pragma once

#include <sqlite3.h>

#include <map>
#include <memory>
#include <set>
#include <string>
#include <vector>

#include "common/messages.h"
#include "common/status.h"
#include "services/memory/commit_log.h"
#include "services/memory/vault.h"

namespace lamem::memory {

struct StoredEpisode {
  int64_t episode_id = 0;
  bool open = false;
  int32_t last_written_step = -1;
  int64_t seed = 0;
  std::string instruction;
  VaultSnapshot short_vault;
  VaultSnapshot long_vault;
};

class VaultStore {
 public:
  // Opens or creates `path`. `full_sync` selects synchronous=FULL.
  // Opening read-write compacts the commit log (keeping every expectation
  // the store does not meet, so a loss stays reported across restarts).
  static Status Open(const std::string& path, bool full_sync, std::unique_ptr<VaultStore>* out);
  static Status OpenReadOnly(const std::string& path, std::unique_ptr<VaultStore>* out);
  ~VaultStore();

  Status SaveEpisode(const StoredEpisode& e);
  // kCorruptData (a checksum, decode or size failure), kDataLost (behind the
  // commit log), kUnknownEpisode (never stored).
  Status LoadEpisode(int64_t episode_id, StoredEpisode* out);
  // Every episode in the store; fails on the first damaged one (lamem-reshard).
  Status LoadAll(std::vector<StoredEpisode>* out);
  Status EraseEpisode(int64_t episode_id);
  Status ListEpisodes(std::vector<int64_t>* ids);
  // Episodes the commit log says were committed that the store lacks entirely.
  std::vector<int64_t> MissingEpisodes();
  // Empty, or why rollback detection is incomplete (no commit log next to a
  // store that has episodes; a damaged commit log record).
  const std::string& commit_log_note() const { return log_note_; }
  const std::string& path() const { return path_; }

  // State transfer between replicas (lamem/memory_sync). ExportEpisode
  // checks the episode as LoadEpisode does, then encodes its rows as stored,
  // each with its CRC32C (an EpisodeSnapshot, vault_store.proto).
  // ImportEpisode checks every row's CRC32C against its key first
  // (kCorruptData, nothing written), then replaces the episode's rows with
  // them in one transaction and records the new state in the commit log;
  // LoadEpisode then reads it back like any other.
  // CheckSnapshot verifies a snapshot without a store and says what it holds.
  struct SnapshotInfo {
    int64_t episode_id = 0;
    int32_t last_written_step = -1;
    int32_t reply_step = -1;  // -1: no stored reply
    bool open = false;
  };
  Status ExportEpisode(int64_t episode_id, std::string* snapshot, int32_t* last_written_step);
  static Status CheckSnapshot(const std::string& snapshot, SnapshotInfo* info);
  Status ImportEpisode(const std::string& snapshot, int64_t* episode_id);

  // Idempotent replay: the MemoryTokens last sent for an episode.
  // `short_unit` is the curator's unit of the step's X_t (see ReplyRecord).
  Status SaveReply(const msg::MemoryTokens& m, const Tensor& short_unit);
  Status LoadReply(int64_t episode_id, int32_t step, msg::MemoryTokens* out, bool* found,
                   Tensor* short_unit = nullptr);

 private:
  VaultStore(sqlite3* db, std::string path) : db_(db), path_(std::move(path)) {}
  static Status OpenImpl(const std::string& path, bool full_sync, bool read_only, std::unique_ptr<VaultStore>* out);
  Status OpenCommitLog(bool read_only, bool full_sync);
  Status Exec(const char* sql);
  Status Check(int rc, const char* what);
  Status StoredReplyStep(int64_t episode_id, int32_t* step);
  sqlite3* db_;
  std::string path_;
  CommitLog log_;
  bool has_log_ = false;  // false for ":memory:" stores
  std::string log_note_;
  // Unit ids known to be on disk, per (episode, vault): the diff base for SaveEpisode.
  std::map<std::pair<int64_t, int>, std::set<int32_t>> stored_ids_;
};

}  // namespace lamem::memory

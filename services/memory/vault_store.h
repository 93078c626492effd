// VaultStore: the memory service's durable, inspectable vaults.
//
// One SQLite database (WAL mode) per memory service data directory:
//   meta(key, value)                         format marker and version
//   episodes(episode_id, record)             EpisodeRecord (protobuf): headers of both vaults
//   units(episode_id, vault, unit_id, record) UnitRecord (protobuf): one vault unit
//   replies(episode_id, step, record)        the last MemoryTokens sent per episode (idempotent replay)
// SaveEpisode() writes one episode's full change in a single transaction:
// units that appeared are inserted, units merged away are deleted, the
// header is replaced. It returns only after the commit, so a unit is durable
// against a crash of the process (synchronous=NORMAL; FULL for power loss)
// before the next step's MemoryTokens go out.
//
// Open() refuses a file that is not a lamem vault store (foreign or corrupt
// database, wrong format marker or version) with kCorruptData, and a unit
// whose record does not decode or whose size disagrees with its header.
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
  static Status Open(const std::string& path, bool full_sync, std::unique_ptr<VaultStore>* out);
  ~VaultStore();

  Status SaveEpisode(const StoredEpisode& e);
  Status LoadEpisode(int64_t episode_id, StoredEpisode* out);
  // Every episode in the store (open ones first are not implied: check `open`).
  Status LoadAll(std::vector<StoredEpisode>* out);
  Status EraseEpisode(int64_t episode_id);
  Status ListEpisodes(std::vector<int64_t>* ids);

  // Idempotent replay: the MemoryTokens last sent for an episode.
  // `short_unit` is the curator's unit of the step's X_t (see ReplyRecord).
  Status SaveReply(const msg::MemoryTokens& m, const Tensor& short_unit);
  Status LoadReply(int64_t episode_id, int32_t step, msg::MemoryTokens* out, bool* found,
                   Tensor* short_unit = nullptr);

 private:
  explicit VaultStore(sqlite3* db) : db_(db) {}
  Status Exec(const char* sql);
  Status Check(int rc, const char* what);
  sqlite3* db_;
  // Unit ids known to be on disk, per (episode, vault): the diff base for SaveEpisode.
  std::map<std::pair<int64_t, int>, std::set<int32_t>> stored_ids_;
};

}  // namespace lamem::memory

// CommitLog: how far each episode of a vault store was committed and
// acknowledged, kept outside SQLite so that a store rolled back under it (a
// `-wal` truncated, deleted or damaged after its commits) is seen as data
// loss instead of quietly serving older vaults.
//
// `<store>.commits` is an append-only file of 24-byte records, each with its
// own CRC32C: after every SaveEpisode commit (episode, last written step,
// open) and after every SaveReply commit (episode, reply step), before the
// service publishes what depends on them. The latest record of an episode is
// its expectation (a reset legitimately lowers the step). A torn last record
// (a crash inside the append) is ignored; replay stops at the first record
// whose checksum fails and says so. The file is not fsync'd unless the store
// is (--full-sync): it is as durable as the commits it describes.
// Rewrite() compacts it to one pair of records per episode (tmp + rename),
// so one read-write opener at a time (the memory service; lamem-reshard with
// the services stopped); readers (lamem-inspect) open it read-only.
// Thread-safety: none; one owner (VaultStore).
#pragma once

#include <cstdint>
#include <map>
#include <string>

#include "common/status.h"

namespace lamem::memory {

struct CommitExpectation {
  int32_t last_written_step = -1;
  int32_t reply_step = -1;
  bool open = true;
  bool erased = false;
};

class CommitLog {
 public:
  // Reads `path` if it exists (found() false otherwise). read_only: never writes.
  Status Open(const std::string& path, bool read_only, bool sync);
  ~CommitLog();

  bool found() const { return found_; }
  // Non-empty when replay stopped at a damaged record: what and where.
  const std::string& damage() const { return damage_; }
  const std::map<int64_t, CommitExpectation>& expected() const { return expected_; }
  const std::string& path() const { return path_; }

  Status RecordSave(int64_t episode, int32_t last_written_step, bool open);
  Status RecordReply(int64_t episode, int32_t step);
  Status RecordErase(int64_t episode);
  // Replaces the file with one record pair per entry of `state` (and keeps it open for appends).
  Status Rewrite(const std::map<int64_t, CommitExpectation>& state);

 private:
  enum Kind : uint8_t { kSave = 1, kReply = 2, kErase = 3 };
  Status Append(Kind kind, int64_t episode, int32_t step, bool open);
  static std::string Encode(Kind kind, int64_t episode, int32_t step, bool open);
  void Apply(Kind kind, int64_t episode, int32_t step, bool open);

  std::string path_;
  bool read_only_ = true, sync_ = false, found_ = false;
  int fd_ = -1;
  std::string damage_;
  std::map<int64_t, CommitExpectation> expected_;
};

}  // namespace lamem::memory

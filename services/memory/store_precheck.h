// PrecheckStore: the memory service's look at its vault store before it
// opens it for writing. Opening read-write lets SQLite recover and later
// checkpoint (fold in and delete) the `-wal`, which would destroy the
// evidence of a damaged or rolled-back store; so the store is first read
// read-only (VaultStore::OpenReadOnly: nothing is written), every episode is
// verified, and if any fails (CORRUPT_DATA, DATA_LOST) or the commit log is
// damaged, the database, its `-wal`, `-shm` and commit log are copied to
// `<store>.damaged-<UTC time>/` for the operator before anything else.
// Thread-safety: none; called once at startup.
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include "common/status.h"

namespace lamem::memory {

struct PrecheckResult {
  std::vector<std::pair<int64_t, Status>> damaged;  // episode, why
  std::string copy_dir;                              // where the copy went; empty when none was needed
};

// A store that does not exist yet passes. A file that is not a vault store
// at all fails with the store's error (nothing is copied: the read-write
// open refuses it before writing, too).
Status PrecheckStore(const std::string& path, PrecheckResult* out);

}  // namespace lamem::memory

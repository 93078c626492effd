// `lamem-inspect vault <store.db>`: a memory service's stored vaults, read
// straight from its SQLite file through memory::VaultStore.
//
// The file is probed read-only first: a missing, empty or foreign database
// (one without the store's tables, or with others) is refused before
// VaultStore::Open, which would otherwise initialise or switch the journal
// mode of whatever file it is given. Everything else (corrupt records, a
// wrong format version) is the store's own error, passed on unchanged.
// Reading is safe while the memory service writes (SQLite WAL readers); the
// store is opened read-only (VaultStore::OpenReadOnly), so inspecting never
// folds in or deletes a `-wal`. An episode that fails its checksums
// (CORRUPT_DATA) or is behind the store's commit log (DATA_LOST) is listed
// as damaged with why, and every intact one is listed as usual.
// Thread-safety: none needed; plain functions on values.
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include "common/status.h"
#include "tools/lamem_inspect_format.h"

namespace lamem::inspect {

struct UnitRow {
  int32_t unit_id = 0;
  int32_t first_step = 0;
  int32_t last_step = 0;
  int32_t merged_count = 0;
  double key_norm = 0;       // |k|
  bool has_next = false;
  double next_cosine = 0;    // cos(k_i, k_{i+1}) (eq. 4: the merge criterion)
};

struct VaultRows {
  uint32_t capacity = 0, rows = 0, dim = 0, appended = 0, merges = 0;
  int32_t next_unit_id = 0;
  std::vector<UnitRow> units;  // temporal order
};

struct EpisodeReport {
  int64_t episode_id = 0;
  bool open = false;
  int32_t last_step = -1;  // last step written to the vaults
  int64_t seed = 0;
  std::string instruction;
  VaultRows short_vault, long_vault;
  Status damage;  // not ok: the episode could not be read back intact (and nothing above is filled)
};

// Exit code of `vault` when the store was read but some episode is damaged.
constexpr int kExitDamaged = 3;

// Every episode, or only `*episode` when episode != nullptr (kUnknownEpisode
// when the store lacks it). Damaged episodes are reports with `damage` set;
// `note` (if given) receives the store's commit-log caveat, if any.
Status LoadVaultReport(const std::string& path, const int64_t* episode, std::vector<EpisodeReport>* out,
                       std::string* note = nullptr);
// units=false: one line per episode; true: every unit of both vaults.
std::string FormatVaultReport(const std::string& path, const std::vector<EpisodeReport>& eps, bool units);
Json VaultReportJson(const std::string& path, const std::vector<EpisodeReport>& eps);

}  // namespace lamem::inspect

// Vault: one bounded, temporally ordered memory vault of LaMem-VLA (§3.3).
//
// A unit is a key (C floats) and a value (rows x C floats, row-major) plus
// bookkeeping: a unit id, the first and last step it covers and how many raw
// units were merged into it. Append() adds a unit at the end; whenever the
// vault then holds more than `capacity` units, the temporally adjacent pair
// whose keys have the highest cosine (eq. 4; ties -> the earliest pair) is
// replaced by the element-wise average of their keys and values (eq. 5).
// The short-term vault (curator values, N_s rows) and the long-term vault
// (action hidden states, N_a rows) both use this class.
//
// Unit ids: every appended unit and every merge result gets a fresh id from a
// per-vault counter, so an id always names one exact content (a store can
// delete the two merged ids and insert the new one).
//
// Export()/Import() copy the units exactly (floats bit-for-bit), for the
// memory service's persistence. Storage is allocated once (capacity + 1
// unit buffers); steady-state Append() does no heap allocation.
//
// Thread-safety: none. One Vault per episode and stream, owned by one thread.
#pragma once

#include <cstddef>
#include <cstdint>
#include <vector>

#include "common/status.h"

namespace lamem::memory {

// Cosine similarity accumulated in double: dot / max(|a| |b|, 1e-8). Both the
// C++ and the PyTorch reference (training/lamem_ref/memory.py) use exactly
// this formula so that argmax / top-K decisions agree.
double Cosine(const float* a, const float* b, size_t n);

struct VaultUnit {
  int32_t unit_id = 0;
  int32_t first_step = 0;
  int32_t last_step = 0;
  int32_t merged_count = 1;   // raw units folded into this one (>= 1)
  std::vector<float> key;     // [dim]
  std::vector<float> value;   // [rows * dim], row-major
};

// Everything needed to rebuild a Vault exactly.
struct VaultSnapshot {
  uint32_t capacity = 0;
  uint32_t rows = 0;
  uint32_t dim = 0;
  int32_t next_unit_id = 0;
  uint32_t appended = 0;      // raw units ever appended
  uint32_t merges = 0;        // merges ever performed
  std::vector<VaultUnit> units;  // temporal order
};

struct VaultUnitSummary {
  int32_t unit_id = 0;
  int32_t first_step = 0;
  int32_t last_step = 0;
  int32_t merged_count = 0;
};

struct VaultSummary {
  uint32_t size = 0;
  uint32_t capacity = 0;
  uint32_t appended = 0;
  uint32_t merges = 0;
  std::vector<VaultUnitSummary> units;
  std::vector<double> adjacent_cosines;  // size - 1 entries: cos(k_i, k_{i+1})
};

class Vault {
 public:
  // capacity L >= 1, rows per value >= 1, dim C >= 1. These come from a
  // validated config; violating them is a programming error and throws
  // std::invalid_argument.
  Vault(uint32_t capacity, uint32_t rows, uint32_t dim);

  uint32_t capacity() const { return capacity_; }
  uint32_t rows() const { return rows_; }
  uint32_t dim() const { return dim_; }
  size_t size() const { return size_; }
  bool empty() const { return size_ == 0; }
  // Last step held, or -1 when empty.
  int32_t last_step() const;

  // Appends a raw unit for `step`, then merges while size > capacity. Errors
  // (vault unchanged): kDuplicate when step == last_step(), kOutOfOrder when
  // it is earlier or negative, kNonFinite for NaN/Inf in key or value.
  // `unit_id`, when given, receives the id of the new raw unit.
  Status Append(int32_t step, const float* key, const float* value, int32_t* unit_id = nullptr);
  // Same, with the key computed as the mean of the value rows (eq. 3 and the
  // long-term vault's "mean-pooled unit").
  Status AppendMeanKey(int32_t step, const float* value, int32_t* unit_id = nullptr);

  const VaultUnit& unit(size_t i) const { return units_[i]; }

  void Clear();
  VaultSummary Summary() const;
  VaultSnapshot Export() const;
  // Replaces the content with `snap` after validating it (dims equal to this
  // vault's, size <= capacity, ids unique and below next_unit_id, steps
  // strictly increasing across units, merged_count >= 1, finite floats).
  // On error returns kCorruptData and leaves the vault unchanged.
  Status Import(const VaultSnapshot& snap);

 private:
  void MergeWhileOverCapacity();
  void MergeAt(size_t i);  // units i and i+1 -> unit i

  uint32_t capacity_, rows_, dim_;
  std::vector<VaultUnit> units_;  // capacity_ + 1 buffers; [0, size_) live
  std::vector<float> scratch_key_;  // AppendMeanKey's key, [dim]
  size_t size_ = 0;
  int32_t next_unit_id_ = 0;
  uint32_t appended_ = 0;
  uint32_t merges_ = 0;
};

}  // namespace lamem::memory

// MemoryModel and MemoryModule: LaMem-VLA's memory path per step (§3.3-3.4).
//
// MemoryModel holds the loaded networks (curator.*, seeker.*,
// condenser.short.*, condenser.long.* from one safetensors file; parts of a
// vault switched off in the config are neither needed nor loaded, and a
// memory consumption that does not condense has no condenser,
// common/model/memory_consumption.h).
// MemoryModule is one episode's state: the short- and long-term vaults and a
// pointer to a MemoryModel (not owned; it must outlive the module). Several
// episodes may share one model.
//
// Per step t (docs/ARCHITECTURE.md "Dataflow"):
//   Read(t, X_t, I)        -> M_short [L_s x C], M_long [L_l x C], trace,
//                             from the vaults holding steps < t (eq. 6-8);
//                             not condensing (MemoryConsumption::Condenses):
//                             instead the retrieved values
//                             Z_v [k_s N_s x C], Z_c [k_l N_a x C] (eq. 7,
//                             temporal order, k = min(K, vault size));
//   Write(t, X_t, H_action) after step t's action tokens exist: appends the
//                             curator's short unit (eq. 3) and H_action as
//                             the long unit, merging past capacity (eq. 4-5).
//                             It is Curate then WriteUnits; the memory
//                             service curates at read time and keeps the unit
//                             with the reply, so a restart between a step's
//                             read and its write loses nothing (X_t is gone).
// A vault switched off (use_short / use_long false) is never written and its
// output is an empty [0 x C] matrix; its trace lists are empty.
//
// Errors (Status, nothing changed): kInvalidArgument for shapes that do not
// match the config, kOutOfRange for too many instruction tokens, kNonFinite
// for NaN/Inf inputs (or a non-finite curator output), kDuplicate / kOutOfOrder
// for a Write whose step is not after the last written step and for a Read
// of a step the vaults already hold.
//
// Thread-safety: none. A MemoryModule and its MemoryModel must be used from
// one thread at a time (the networks own scratch buffers); give each worker
// thread its own MemoryModel.
#pragma once

#include <memory>

#include "common/messages.h"
#include "common/model/memory_consumption.h"
#include "common/nn/mat.h"
#include "common/status.h"
#include "common/nn/safetensors.h"
#include "services/memory/condenser.h"
#include "services/memory/curator.h"
#include "services/memory/memory_dims.h"
#include "services/memory/seeker.h"
#include "services/memory/vault.h"

namespace lamem::memory {

class MemoryModel {
 public:
  // Validates `d` and loads the weights it needs from `st`.
  static Status Load(const MemoryDims& d, const weights::SafeTensors& st, std::unique_ptr<MemoryModel>* out);
  const MemoryDims& dims() const { return dims_; }
  // Who consumes the read: does Read condense (eq. 8) or return Z (eq. 7)?
  const MemoryConsumption& consumption() const { return *consumption_; }

  Curator& curator() { return curator_; }
  Seeker& seeker() { return seeker_; }
  Condenser& condenser_short() { return short_; }
  Condenser& condenser_long() { return long_; }

 private:
  MemoryModel() = default;
  MemoryDims dims_;
  std::unique_ptr<const MemoryConsumption> consumption_;
  Curator curator_;
  Seeker seeker_;
  Condenser short_, long_;
};

// Output of Read. Reuse one instance across steps: its buffers are kept.
struct MemoryReadout {
  nn::Mat m_short;          // M_short [L_s x C] (raw_retrieval, weaver_raw: Z_v), or [0 x C] when use_short is false
  nn::Mat m_long;           // M_long  [L_l x C] (raw_retrieval, weaver_raw: Z_c), or [0 x C] when use_long is false
  nn::Mat q_t;              // Q_t [K_q x C] (the seeker's query tokens)
  msg::RetrievalTrace trace;  // unit ids and cosines in temporal order, vault sizes
};

class MemoryModule {
 public:
  explicit MemoryModule(MemoryModel* model);

  Status Read(int32_t step, const nn::Mat& x, const nn::Mat& instr, MemoryReadout* out);
  Status Write(int32_t step, const nn::Mat& x, const nn::Mat& h_action);
  // The short-term unit v_s [N_s x C] of X_t (eq. 3); [0 x C] when use_short
  // is false. Changes no vault.
  Status Curate(int32_t step, const nn::Mat& x, nn::Mat* unit);
  // Write with the unit already curated.
  Status WriteUnits(int32_t step, const nn::Mat& short_unit, const nn::Mat& h_action);

  // Forgets everything (a new episode).
  void Reset();
  // Last step written, -1 before the first Write.
  int32_t last_written_step() const { return last_written_; }

  const Vault& short_vault() const { return short_; }
  const Vault& long_vault() const { return long_; }
  // Restores both vaults (e.g. from the memory service's store) and the
  // last written step; validates both snapshots before changing anything.
  Status Import(const VaultSnapshot& short_snap, const VaultSnapshot& long_snap, int32_t last_written_step);

  // Fills a VaultState message's vault fields (capacity, merges, units).
  void FillVaultState(msg::VaultState* out) const;

 private:
  Status CheckRows(const char* what, const nn::Mat& m, int rows) const;
  Status CheckWriteStep(int32_t step) const;

  MemoryModel* model_;
  MemoryDims d_;
  Vault short_, long_;
  int32_t last_written_ = -1;
  Retrieval ret_;
  std::vector<const float*> unit_ptrs_;
  std::vector<float> coded_;  // retrieved values + their time code (memory.time_code > 0)
  nn::Mat v_s_;  // the curator's unit for Write
};

}  // namespace lamem::memory

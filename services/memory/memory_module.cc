#include "services/memory/memory_module.h"

#include <algorithm>
#include <cmath>
#include <string>

#include "services/memory/time_code.h"

namespace lamem::memory {

namespace {

bool Finite(const nn::Mat& m) {
  const float* p = m.data();
  for (size_t i = 0; i < m.size(); ++i)
    if (!std::isfinite(p[i])) return false;
  return true;
}

// A vault switched off still needs valid sizes to construct; it stays empty.
uint32_t AtLeast1(int v) { return v > 0 ? static_cast<uint32_t>(v) : 1u; }

}  // namespace

Status MemoryModel::Load(const MemoryDims& d, const weights::SafeTensors& st,
                         std::unique_ptr<MemoryModel>* out) {
  LAMEM_RETURN_IF_ERROR(d.Validate());
  std::unique_ptr<MemoryModel> m(new MemoryModel());
  m->dims_ = d;
  m->consumption_ = MemoryConsumption::Create(d.m, d.n_action_tokens);
  const bool condenses = m->consumption_->Condenses();
  if (d.m.use_short) LAMEM_RETURN_IF_ERROR(m->curator_.Load(st, d));
  if (d.any()) LAMEM_RETURN_IF_ERROR(m->seeker_.Load(st, d));
  // A consumption of the raw units exports no condenser.* (build_model.py drops it).
  if (d.m.use_short && condenses)
    LAMEM_RETURN_IF_ERROR(m->short_.Load(st, d, d.m.n_short_latents, "condenser.short"));
  if (d.m.use_long && condenses)
    LAMEM_RETURN_IF_ERROR(m->long_.Load(st, d, d.m.n_long_latents, "condenser.long"));
  *out = std::move(m);
  return Status::Ok();
}

MemoryModule::MemoryModule(MemoryModel* model)
    : model_(model),
      d_(model->dims()),
      short_(AtLeast1(d_.m.capacity), AtLeast1(d_.m.n_short_tokens), AtLeast1(d_.hidden)),
      long_(AtLeast1(d_.m.capacity), AtLeast1(d_.n_action_tokens), AtLeast1(d_.hidden)) {
  unit_ptrs_.reserve(AtLeast1(d_.m.top_k));
}

Status MemoryModule::CheckRows(const char* what, const nn::Mat& m, int rows) const {
  if (m.cols() != d_.hidden || (rows >= 0 && m.rows() != rows))
    return Status(ErrorCode::kInvalidArgument,
                  std::string("memory: ") + what + " is [" + std::to_string(m.rows()) + " x " +
                      std::to_string(m.cols()) + "], expected [" + (rows >= 0 ? std::to_string(rows) : "N") +
                      " x " + std::to_string(d_.hidden) + "]");
  if (!Finite(m)) return Status(ErrorCode::kNonFinite, std::string("memory: ") + what + " holds NaN or Inf");
  return Status::Ok();
}

Status MemoryModule::Read(int32_t step, const nn::Mat& x, const nn::Mat& instr, MemoryReadout* out) {
  // The vaults must hold only steps < t (a Read after Write(t) would leak step t).
  if (step < 0)
    return Status(ErrorCode::kOutOfOrder, "memory: read of negative step " + std::to_string(step));
  if (step <= last_written_)
    return Status(step == last_written_ ? ErrorCode::kDuplicate : ErrorCode::kOutOfOrder,
                  "memory: read of step " + std::to_string(step) + " but the vaults already hold step " +
                      std::to_string(last_written_));
  out->m_short.Resize(0, d_.hidden);
  out->m_long.Resize(0, d_.hidden);
  // clear(), not reassignment: keeps the vectors' capacity across steps.
  out->trace.short_unit_ids.clear();
  out->trace.short_scores.clear();
  out->trace.long_unit_ids.clear();
  out->trace.long_scores.clear();
  out->trace.short_vault_size = out->trace.long_vault_size = 0;
  if (!d_.any()) {
    out->q_t.Resize(0, d_.hidden);
    return Status::Ok();
  }
  LAMEM_RETURN_IF_ERROR(CheckRows("X_t", x, d_.n_image_tokens));
  if (d_.max_instruction_tokens > 0 && instr.rows() > d_.max_instruction_tokens)
    return Status(ErrorCode::kOutOfRange, "memory: " + std::to_string(instr.rows()) +
                                              " instruction tokens exceed llm.max_instruction_tokens=" +
                                              std::to_string(d_.max_instruction_tokens));
  if (instr.rows() > 0 || instr.cols() != 0) LAMEM_RETURN_IF_ERROR(CheckRows("I", instr, -1));

  model_->seeker().BuildQuery(x, instr, &out->q_t);  // eq. 6
  const float* q = model_->seeker().query_vector();

  auto condense = [&](const Vault& vault, Condenser& former, nn::Mat* m, std::vector<int32_t>* ids,
                      std::vector<float>* scores, uint32_t* size) {
    RetrieveTopK(q, vault, d_.m.top_k, &ret_);  // eq. 7
    unit_ptrs_.clear();
    ids->clear();
    scores->clear();
    const size_t block = vault.rows() * static_cast<size_t>(d_.hidden);
    if (d_.m.time_code > 0) coded_.resize(block * ret_.index.size());
    for (size_t i = 0; i < ret_.index.size(); ++i) {
      const VaultUnit& u = vault.unit(ret_.index[i]);
      if (d_.m.time_code > 0) {  // Z gets each unit's time code; the vault keeps the value as written
        AddTimeCode(u.first_step, u.last_step, d_.m.time_code, d_.hidden, static_cast<int>(vault.rows()),
                    u.value.data(), coded_.data() + block * i);
        unit_ptrs_.push_back(coded_.data() + block * i);
      } else {
        unit_ptrs_.push_back(u.value.data());
      }
      ids->push_back(u.unit_id);
      scores->push_back(static_cast<float>(ret_.score[i]));
    }
    *size = static_cast<uint32_t>(vault.size());
    if (!model_->consumption().Condenses()) {  // Z = the retrieved values, in temporal order (eq. 7)
      const int rows = static_cast<int>(vault.rows());
      m->Resize(rows * static_cast<int>(unit_ptrs_.size()), d_.hidden);
      for (size_t i = 0; i < unit_ptrs_.size(); ++i)
        std::copy(unit_ptrs_[i], unit_ptrs_[i] + static_cast<size_t>(rows) * d_.hidden, m->row(rows * static_cast<int>(i)));
      return;
    }
    former.Forward(out->q_t, unit_ptrs_.data(), static_cast<int>(unit_ptrs_.size()),
                   static_cast<int>(vault.rows()), m);  // eq. 8
  };
  if (d_.m.use_short)
    condense(short_, model_->condenser_short(), &out->m_short, &out->trace.short_unit_ids,
             &out->trace.short_scores, &out->trace.short_vault_size);
  if (d_.m.use_long)
    condense(long_, model_->condenser_long(), &out->m_long, &out->trace.long_unit_ids,
             &out->trace.long_scores, &out->trace.long_vault_size);
  return Status::Ok();
}

Status MemoryModule::Write(int32_t step, const nn::Mat& x, const nn::Mat& h_action) {
  LAMEM_RETURN_IF_ERROR(CheckWriteStep(step));
  LAMEM_RETURN_IF_ERROR(Curate(step, x, &v_s_));
  return WriteUnits(step, v_s_, h_action);
}

Status MemoryModule::CheckWriteStep(int32_t step) const {
  if (step < 0)
    return Status(ErrorCode::kOutOfOrder, "memory: write of negative step " + std::to_string(step));
  if (step <= last_written_)
    return Status(step == last_written_ ? ErrorCode::kDuplicate : ErrorCode::kOutOfOrder,
                  "memory: write of step " + std::to_string(step) + " after step " +
                      std::to_string(last_written_) + " (writes must increase)");
  return Status::Ok();
}

Status MemoryModule::Curate(int32_t step, const nn::Mat& x, nn::Mat* unit) {
  if (!d_.m.use_short) {
    unit->Resize(0, d_.hidden);
    return Status::Ok();
  }
  LAMEM_RETURN_IF_ERROR(CheckRows("X_t", x, d_.n_image_tokens));
  model_->curator().Forward(x, unit);  // eq. 3
  if (!Finite(*unit))
    return Status(ErrorCode::kNonFinite, "memory: curator output for step " + std::to_string(step) +
                                             " is not finite (weights or input out of range)");
  return Status::Ok();
}

Status MemoryModule::WriteUnits(int32_t step, const nn::Mat& short_unit, const nn::Mat& h_action) {
  LAMEM_RETURN_IF_ERROR(CheckWriteStep(step));
  // Validate everything before touching either vault, so a bad write changes nothing.
  if (d_.m.use_short) LAMEM_RETURN_IF_ERROR(CheckRows("v_s", short_unit, d_.m.n_short_tokens));
  if (d_.m.use_long) LAMEM_RETURN_IF_ERROR(CheckRows("H_action", h_action, d_.n_action_tokens));
  if (d_.m.use_short) LAMEM_RETURN_IF_ERROR(short_.AppendMeanKey(step, short_unit.data()));
  if (d_.m.use_long) LAMEM_RETURN_IF_ERROR(long_.AppendMeanKey(step, h_action.data()));
  last_written_ = step;
  return Status::Ok();
}

void MemoryModule::Reset() {
  short_.Clear();
  long_.Clear();
  last_written_ = -1;
}

Status MemoryModule::Import(const VaultSnapshot& short_snap, const VaultSnapshot& long_snap,
                            int32_t last_written_step) {
  for (const VaultSnapshot* s : {&short_snap, &long_snap})
    for (const VaultUnit& u : s->units)
      if (u.last_step > last_written_step)
        return Status(ErrorCode::kCorruptData, "memory: a vault unit covers step " +
                                                   std::to_string(u.last_step) + " after the last written step " +
                                                   std::to_string(last_written_step));
  // Validate both by importing into copies first; then swap in.
  Vault s = short_, l = long_;
  LAMEM_RETURN_IF_ERROR(s.Import(short_snap));
  LAMEM_RETURN_IF_ERROR(l.Import(long_snap));
  short_ = std::move(s);
  long_ = std::move(l);
  last_written_ = last_written_step;
  return Status::Ok();
}

void MemoryModule::FillVaultState(msg::VaultState* out) const {
  const VaultSummary s = short_.Summary(), l = long_.Summary();
  out->capacity = static_cast<uint32_t>(d_.m.capacity);
  out->last_step = last_written_;
  out->short_merges = s.merges;
  out->long_merges = l.merges;
  auto fill = [](const VaultSummary& v, std::vector<msg::VaultUnitInfo>* units) {
    units->clear();
    for (size_t i = 0; i < v.units.size(); ++i) {
      msg::VaultUnitInfo u;
      u.unit_id = v.units[i].unit_id;
      u.first_step = v.units[i].first_step;
      u.last_step = v.units[i].last_step;
      u.merged_count = v.units[i].merged_count;
      u.next_key_cosine = i < v.adjacent_cosines.size() ? static_cast<float>(v.adjacent_cosines[i]) : 0.0f;
      units->push_back(u);
    }
  };
  fill(s, &out->short_units);
  fill(l, &out->long_units);
}

}  // namespace lamem::memory

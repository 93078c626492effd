#include "services/memory/vault.h"

#include <algorithm>
#include <cmath>
#include <stdexcept>
#include <string>
#include <unordered_set>

namespace lamem::memory {

namespace {

bool AllFinite(const float* p, size_t n) {
  for (size_t i = 0; i < n; ++i)
    if (!std::isfinite(p[i])) return false;
  return true;
}

Status Corrupt(const std::string& what) {
  return Status(ErrorCode::kCorruptData, "vault snapshot: " + what);
}

}  // namespace

double Cosine(const float* a, const float* b, size_t n) {
  double dot = 0, na = 0, nb = 0;
  for (size_t i = 0; i < n; ++i) {
    dot += double(a[i]) * b[i];
    na += double(a[i]) * a[i];
    nb += double(b[i]) * b[i];
  }
  // The clamp keeps a zero key from producing NaN; such a key scores 0.
  return dot / std::max(std::sqrt(na) * std::sqrt(nb), 1e-8);
}

Vault::Vault(uint32_t capacity, uint32_t rows, uint32_t dim)
    : capacity_(capacity), rows_(rows), dim_(dim) {
  if (capacity == 0 || rows == 0 || dim == 0)
    throw std::invalid_argument("vault: capacity, rows and dim must be >= 1 (got " + std::to_string(capacity) + ", " +
         std::to_string(rows) + ", " + std::to_string(dim) + ")");
  // One spare buffer: Append() writes unit L+1 before the merge brings the
  // size back to L.
  units_.resize(size_t(capacity) + 1);
  scratch_key_.resize(dim);
  for (auto& u : units_) {
    u.key.resize(dim);
    u.value.resize(size_t(rows) * dim);
  }
}

int32_t Vault::last_step() const { return size_ == 0 ? -1 : units_[size_ - 1].last_step; }

Status Vault::Append(int32_t step, const float* key, const float* value, int32_t* unit_id) {
  if (step < 0)
    return Status(ErrorCode::kOutOfOrder, "vault: step must be >= 0, got " + std::to_string(step));
  if (size_ > 0 && step == last_step())
    return Status(ErrorCode::kDuplicate,
                  "vault: step " + std::to_string(step) + " is already stored");
  if (size_ > 0 && step < last_step())
    return Status(ErrorCode::kOutOfOrder, "vault: step " + std::to_string(step) +
                                              " is before the last stored step " +
                                              std::to_string(last_step()));
  if (!AllFinite(key, dim_) || !AllFinite(value, size_t(rows_) * dim_))
    return Status(ErrorCode::kNonFinite,
                  "vault: non-finite key or value for step " + std::to_string(step));
  VaultUnit& u = units_[size_];
  std::copy(key, key + dim_, u.key.begin());
  std::copy(value, value + size_t(rows_) * dim_, u.value.begin());
  u.unit_id = next_unit_id_++;
  u.first_step = u.last_step = step;
  u.merged_count = 1;
  ++size_;
  ++appended_;
  if (unit_id) *unit_id = u.unit_id;
  MergeWhileOverCapacity();
  return Status::Ok();
}

Status Vault::AppendMeanKey(int32_t step, const float* value, int32_t* unit_id) {
  // Mean over rows, accumulated in double (the reference does the same).
  for (uint32_t c = 0; c < dim_; ++c) {
    double s = 0;
    for (uint32_t r = 0; r < rows_; ++r) s += value[size_t(r) * dim_ + c];
    scratch_key_[c] = float(s / rows_);
  }
  return Append(step, scratch_key_.data(), value, unit_id);
}

void Vault::MergeWhileOverCapacity() {
  while (size_ > capacity_) {
    // eq. 4: argmax over adjacent key cosines; strict '>' keeps the earliest on ties.
    size_t best = 0;
    double best_cos = Cosine(units_[0].key.data(), units_[1].key.data(), dim_);
    for (size_t i = 1; i + 1 < size_; ++i) {
      const double c = Cosine(units_[i].key.data(), units_[i + 1].key.data(), dim_);
      if (c > best_cos) {
        best_cos = c;
        best = i;
      }
    }
    MergeAt(best);
  }
}

void Vault::MergeAt(size_t i) {
  // eq. 5: plain average of keys and values (not weighted by merged_count).
  VaultUnit& a = units_[i];
  const VaultUnit& b = units_[i + 1];
  for (size_t c = 0; c < a.key.size(); ++c) a.key[c] = (a.key[c] + b.key[c]) * 0.5f;
  for (size_t c = 0; c < a.value.size(); ++c) a.value[c] = (a.value[c] + b.value[c]) * 0.5f;
  a.last_step = b.last_step;
  a.merged_count += b.merged_count;
  a.unit_id = next_unit_id_++;
  // Move b's buffer behind the live range (vector swaps, no allocation).
  std::rotate(units_.begin() + i + 1, units_.begin() + i + 2, units_.begin() + size_);
  --size_;
  ++merges_;
}

void Vault::Clear() {
  size_ = 0;
  next_unit_id_ = 0;
  appended_ = 0;
  merges_ = 0;
}

VaultSummary Vault::Summary() const {
  VaultSummary s;
  s.size = uint32_t(size_);
  s.capacity = capacity_;
  s.appended = appended_;
  s.merges = merges_;
  s.units.reserve(size_);
  for (size_t i = 0; i < size_; ++i) {
    const VaultUnit& u = units_[i];
    s.units.push_back({u.unit_id, u.first_step, u.last_step, u.merged_count});
    if (i + 1 < size_)
      s.adjacent_cosines.push_back(Cosine(u.key.data(), units_[i + 1].key.data(), dim_));
  }
  return s;
}

VaultSnapshot Vault::Export() const {
  VaultSnapshot s;
  s.capacity = capacity_;
  s.rows = rows_;
  s.dim = dim_;
  s.next_unit_id = next_unit_id_;
  s.appended = appended_;
  s.merges = merges_;
  s.units.assign(units_.begin(), units_.begin() + size_);
  return s;
}

Status Vault::Import(const VaultSnapshot& snap) {
  if (snap.capacity != capacity_ || snap.rows != rows_ || snap.dim != dim_)
    return Corrupt("snapshot shape (capacity " + std::to_string(snap.capacity) + ", rows " +
         std::to_string(snap.rows) + ", dim " + std::to_string(snap.dim) +
         ") does not match the vault (" + std::to_string(capacity_) + ", " +
         std::to_string(rows_) + ", " + std::to_string(dim_) + ")");
  if (snap.units.size() > capacity_)
    return Corrupt("snapshot holds " + std::to_string(snap.units.size()) + " units, capacity is " +
         std::to_string(capacity_));
  std::unordered_set<int32_t> ids;
  int64_t raw = 0;
  for (size_t i = 0; i < snap.units.size(); ++i) {
    const VaultUnit& u = snap.units[i];
    const std::string at = "unit " + std::to_string(i) + ": ";
    if (u.key.size() != dim_ || u.value.size() != size_t(rows_) * dim_)
      return Corrupt(at + "key/value sizes " + std::to_string(u.key.size()) + "/" +
           std::to_string(u.value.size()) + " do not match dim " + std::to_string(dim_) +
           " and rows " + std::to_string(rows_));
    if (u.unit_id < 0 || u.unit_id >= snap.next_unit_id || !ids.insert(u.unit_id).second)
      return Corrupt(at + "unit id " + std::to_string(u.unit_id) + " is negative, duplicated or >= next id " +
           std::to_string(snap.next_unit_id));
    if (u.first_step < 0 || u.first_step > u.last_step)
      return Corrupt(at + "bad step range [" + std::to_string(u.first_step) + ", " +
           std::to_string(u.last_step) + "]");
    if (i > 0 && u.first_step <= snap.units[i - 1].last_step)
      return Corrupt(at + "steps overlap or are out of temporal order");
    if (u.merged_count < 1 || int64_t(u.merged_count) > int64_t(u.last_step) - u.first_step + 1)
      return Corrupt(at + "merged_count " + std::to_string(u.merged_count) + " impossible for its step range");
    if (!AllFinite(u.key.data(), u.key.size()) || !AllFinite(u.value.data(), u.value.size()))
      return Corrupt(at + "non-finite key or value");
    raw += u.merged_count;
  }
  if (raw > snap.appended)
    return Corrupt("units hold " + std::to_string(raw) + " raw units but only " +
         std::to_string(snap.appended) + " were appended");
  // Validated: copy into the preallocated buffers.
  for (size_t i = 0; i < snap.units.size(); ++i) {
    VaultUnit& d = units_[i];
    const VaultUnit& u = snap.units[i];
    d.unit_id = u.unit_id;
    d.first_step = u.first_step;
    d.last_step = u.last_step;
    d.merged_count = u.merged_count;
    std::copy(u.key.begin(), u.key.end(), d.key.begin());
    std::copy(u.value.begin(), u.value.end(), d.value.begin());
  }
  size_ = snap.units.size();
  next_unit_id_ = snap.next_unit_id;
  appended_ = snap.appended;
  merges_ = snap.merges;
  return Status::Ok();
}

}  // namespace lamem::memory

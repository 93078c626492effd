#include "services/memory/condenser.h"

#include <cstring>

#include "services/memory/slot_mask.h"

namespace lamem::memory {

Status Condenser::Load(const weights::SafeTensors& st, const MemoryDims& d, int n_slots,
                       const std::string& prefix) {
  dim_ = d.hidden;
  slots_ = n_slots;
  LAMEM_RETURN_IF_ERROR(LoadBlocks(st, d, prefix, &blocks_, &tail_, &has_tail_));
  LAMEM_RETURN_IF_ERROR(norm_.Load(st, prefix + ".norm", dim_, true, d.ln_eps));
  LAMEM_RETURN_IF_ERROR(proj_.Load(st, prefix + ".proj", dim_, dim_, true));
  LAMEM_RETURN_IF_ERROR(st.ReadMat(prefix + ".slots", {slots_, dim_}, &slot_init_));
  return Status::Ok();
}

void Condenser::Forward(const nn::Mat& q_t, const float* const* units, int n_units, int rows_per_unit,
                        nn::Mat* out) {
  const int n_z = n_units * rows_per_unit;
  const int n_ctx = q_t.rows() + n_z;
  seq_.Resize(n_ctx + slots_, dim_);
  seq_.CopyRowsFrom(q_t, 0, q_t.rows(), 0);
  const size_t unit_floats = static_cast<size_t>(rows_per_unit) * dim_;
  for (int u = 0; u < n_units; ++u)
    std::memcpy(seq_.row(q_t.rows() + u * rows_per_unit), units[u], unit_floats * sizeof(float));
  Run(n_ctx, out);
}

void Condenser::Forward(const nn::Mat& q_t, const nn::Mat& z, nn::Mat* out) {
  const int n_ctx = q_t.rows() + z.rows();
  seq_.Resize(n_ctx + slots_, dim_);
  seq_.CopyRowsFrom(q_t, 0, q_t.rows(), 0);
  if (z.rows() > 0) seq_.CopyRowsFrom(z, 0, z.rows(), q_t.rows());
  Run(n_ctx, out);
}

void Condenser::Run(int n_ctx, nn::Mat* out) {
  seq_.CopyRowsFrom(slot_init_, 0, slots_, n_ctx);
  BuildSlotMask(n_ctx, slots_, &mask_);  // eq. 8: slots see all, the rest never see slots
  const nn::AttnMask mask = nn::AttnMask::Dense(mask_.data());
  for (auto& b : blocks_) b.Forward(&seq_, mask);
  if (has_tail_) tail_.Forward(&seq_, n_ctx);
  normed_.Resize(slots_, dim_);
  for (int i = 0; i < slots_; ++i) norm_.ForwardRow(seq_.row(n_ctx + i), normed_.row(i));
  proj_.Forward(normed_, out);
}

}  // namespace lamem::memory

#include "services/memory/seeker.h"

#include <algorithm>

#include "services/memory/slot_mask.h"

namespace lamem::memory {

Status Seeker::Load(const weights::SafeTensors& st, const MemoryDims& d, const std::string& prefix) {
  dim_ = d.hidden;
  slots_ = d.m.n_query_slots;
  LAMEM_RETURN_IF_ERROR(LoadBlocks(st, d, prefix, &blocks_, &tail_, &has_tail_));
  LAMEM_RETURN_IF_ERROR(norm_.Load(st, prefix + ".norm", dim_, true, d.ln_eps));
  LAMEM_RETURN_IF_ERROR(st.ReadMat(prefix + ".query_init", {slots_, dim_}, &query_init_));
  q_vec_.assign(dim_, 0.0f);
  return Status::Ok();
}

void Seeker::BuildQuery(const nn::Mat& x, const nn::Mat& instr, nn::Mat* q_t) {
  const int n_ctx = x.rows() + instr.rows();
  seq_.Resize(n_ctx + slots_, dim_);
  seq_.CopyRowsFrom(x, 0, x.rows(), 0);
  if (instr.rows() > 0) seq_.CopyRowsFrom(instr, 0, instr.rows(), x.rows());
  seq_.CopyRowsFrom(query_init_, 0, slots_, n_ctx);
  BuildSlotMask(n_ctx, slots_, &mask_);  // eq. 6's mask
  const nn::AttnMask mask = nn::AttnMask::Dense(mask_.data());
  for (auto& b : blocks_) b.Forward(&seq_, mask);
  if (has_tail_) tail_.Forward(&seq_, n_ctx);
  q_t->Resize(slots_, dim_);
  for (int i = 0; i < slots_; ++i) norm_.ForwardRow(seq_.row(n_ctx + i), q_t->row(i));
  for (int c = 0; c < dim_; ++c) {
    double s = 0;
    for (int i = 0; i < slots_; ++i) s += q_t->at(i, c);
    q_vec_[c] = static_cast<float>(s / slots_);
  }
}

void RetrieveTopK(const float* q, const Vault& vault, int k, Retrieval* out) {
  const int n = static_cast<int>(vault.size());
  out->ranked.clear();
  for (int i = 0; i < n; ++i) out->ranked.emplace_back(Cosine(q, vault.unit(i).key.data(), vault.dim()), i);
  const int keep = std::min(k, n);
  // Higher score first; equal scores -> lower index first.
  std::partial_sort(out->ranked.begin(), out->ranked.begin() + keep, out->ranked.end(),
                    [](const std::pair<double, int>& a, const std::pair<double, int>& b) {
                      return a.first > b.first || (a.first == b.first && a.second < b.second);
                    });
  // Back to temporal order for the condenser.
  std::sort(out->ranked.begin(), out->ranked.begin() + keep,
            [](const std::pair<double, int>& a, const std::pair<double, int>& b) { return a.second < b.second; });
  out->index.resize(keep);
  out->score.resize(keep);
  for (int i = 0; i < keep; ++i) {
    out->index[i] = out->ranked[i].second;
    out->score[i] = out->ranked[i].first;
  }
}

}  // namespace lamem::memory

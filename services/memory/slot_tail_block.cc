#include "services/memory/slot_tail_block.h"

#include "common/nn/activations.h"
#include "services/memory/memory_dims.h"

namespace lamem::memory {

Status SlotTailBlock::Load(const weights::SafeTensors& st, const std::string& prefix,
                           const nn::BlockOptions& opt) {
  if (opt.heads <= 0 || opt.dim % opt.heads)
    return Status(ErrorCode::kInvalidArgument, prefix + ": dim not divisible by heads");
  if (opt.layerscale || !opt.norm_affine || opt.act != nn::Activation::kGeluErf)
    return Status(ErrorCode::kInvalidArgument, prefix + ": SlotTailBlock supports the memory block options only");
  dim_ = opt.dim;
  heads_ = opt.heads;
  LAMEM_RETURN_IF_ERROR(norm1_.Load(st, prefix + ".norm1", dim_, true, opt.norm_eps));
  LAMEM_RETURN_IF_ERROR(qkv_.Load(st, prefix + ".attn.qkv", dim_, 3 * dim_, opt.qkv_bias, opt.precision));
  LAMEM_RETURN_IF_ERROR(proj_.Load(st, prefix + ".attn.proj", dim_, dim_, true, opt.precision));
  LAMEM_RETURN_IF_ERROR(norm2_.Load(st, prefix + ".norm2", dim_, true, opt.norm_eps));
  LAMEM_RETURN_IF_ERROR(fc1_.Load(st, prefix + ".mlp.fc1", dim_, opt.mlp_hidden, true, opt.precision));
  LAMEM_RETURN_IF_ERROR(fc2_.Load(st, prefix + ".mlp.fc2", opt.mlp_hidden, dim_, true, opt.precision));
  return Status::Ok();
}

void SlotTailBlock::Forward(nn::Mat* x, int first) {
  const int T = x->rows(), n = T - first, D = dim_;
  // Keys and values come from every row.
  norm1_.Forward(*x, &h_);
  qkv_.Forward(h_, &qkv_out_);
  const float* q = qkv_out_.row(first);
  const float* k = qkv_out_.data() + D;
  const float* v = qkv_out_.data() + 2 * D;
  attn_.Resize(n, D);
  // Slot rows see all rows: no mask (eq. 6 / eq. 8).
  nn::Attend(q, 3 * D, k, 3 * D, v, 3 * D, n, T, heads_, D / heads_, nn::AttnMask::None(), attn_.data(), D,
             &scratch_);
  proj_.Forward(attn_, &a_);
  for (int r = 0; r < n; ++r) {
    float* xr = x->row(first + r);
    const float* ar = a_.row(r);
    for (int i = 0; i < D; ++i) xr[i] += ar[i];
  }
  h_.Resize(n, D);
  for (int r = 0; r < n; ++r) norm2_.ForwardRow(x->row(first + r), h_.row(r));
  fc1_.Forward(h_, &m_);
  nn::GeluErf(&m_);
  fc2_.Forward(m_, &a_);
  for (int r = 0; r < n; ++r) {
    float* xr = x->row(first + r);
    const float* ar = a_.row(r);
    for (int i = 0; i < D; ++i) xr[i] += ar[i];
  }
}

Status LoadBlocks(const weights::SafeTensors& st, const MemoryDims& d, const std::string& prefix,
                  std::vector<nn::TransformerBlock>* full, SlotTailBlock* tail, bool* has_tail) {
  const nn::BlockOptions opt = MemoryBlockOptions(d);
  const int n = d.m.blocks;
  full->clear();
  full->resize(n > 0 ? n - 1 : 0);
  for (int i = 0; i + 1 < n; ++i)
    LAMEM_RETURN_IF_ERROR((*full)[i].Load(st, prefix + ".blocks." + std::to_string(i), opt));
  *has_tail = n > 0;
  if (n > 0) LAMEM_RETURN_IF_ERROR(tail->Load(st, prefix + ".blocks." + std::to_string(n - 1), opt));
  return Status::Ok();
}

}  // namespace lamem::memory

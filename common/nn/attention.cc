#include "common/nn/attention.h"

#include <algorithm>
#include <cmath>
#include <limits>

#include <Eigen/Core>

#include "common/nn/activations.h"

namespace lamem::nn {

using RowMat = Eigen::Matrix<float, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>;
using Stride = Eigen::OuterStride<>;
using CMap = Eigen::Map<const RowMat, 0, Stride>;
using MMap = Eigen::Map<RowMat, 0, Stride>;

void Rope::Init(int head_dim, float theta, int max_pos) {
  dh_ = head_dim;
  max_pos_ = max_pos;
  const int half = head_dim / 2;
  cos_.assign(static_cast<size_t>(max_pos) * half, 0.f);
  sin_.assign(cos_.size(), 0.f);
  for (int i = 0; i < half; ++i) {
    // Same float32 arithmetic as the reference: 1 / theta^(2i/dh), pos * inv_freq.
    const float inv_freq = 1.0f / std::pow(theta, static_cast<float>(2 * i) / static_cast<float>(head_dim));
    for (int p = 0; p < max_pos; ++p) {
      const float a = static_cast<float>(p) * inv_freq;
      cos_[static_cast<size_t>(p) * half + i] = std::cos(a);
      sin_[static_cast<size_t>(p) * half + i] = std::sin(a);
    }
  }
}

void Rope::Apply(float* x, int T, int ld, int heads, int pos0) const {
  const int half = dh_ / 2;
  for (int t = 0; t < T; ++t) {
    const float* c = &cos_[static_cast<size_t>(pos0 + t) * half];
    const float* s = &sin_[static_cast<size_t>(pos0 + t) * half];
    for (int h = 0; h < heads; ++h) {
      float* v = x + static_cast<size_t>(t) * ld + static_cast<size_t>(h) * dh_;
      for (int i = 0; i < half; ++i) {
        const float x1 = v[i], x2 = v[i + half];
        v[i] = x1 * c[i] - x2 * s[i];
        v[i + half] = x2 * c[i] + x1 * s[i];
      }
    }
  }
}

void Attend(const float* q, int ldq, const float* k, int ldk, const float* v, int ldv, int Tq, int Tk,
            int heads, int head_dim, const AttnMask& mask, float* out, int ldo, AttnScratch* scratch) {
  scratch->scores.Resize(heads * Tq, Tk);
  const float scale = 1.0f / std::sqrt(static_cast<float>(head_dim));
  const float ninf = -std::numeric_limits<float>::infinity();
  // Small attention (DiT, memory formers) stays on one thread: a parallel
  // region costs more than it saves there, and far more when the cores are
  // shared with other processes (spinning barriers).
  const long long work = static_cast<long long>(heads) * Tq * Tk * head_dim;
  const bool parallel = work >= (1LL << 20);
  // On the serial path Eigen's GEMM would start its own OpenMP team (it only
  // stays single-threaded inside an active parallel region): use its
  // coefficient-based product there instead, which never threads.
  const bool lazy = !parallel;
#pragma omp parallel for schedule(static) if (parallel)
  for (int h = 0; h < heads; ++h) {
    const size_t off = static_cast<size_t>(h) * head_dim;
    // Causal attention runs in blocks of query rows, each against only the
    // keys it may see (about half the work of the full square).
    const int block = mask.kind == AttnMask::Kind::kCausal ? 32 : Tq;
    for (int i0 = 0; i0 < Tq; i0 += block) {
      const int nq = std::min(block, Tq - i0);
      const int nk = mask.kind == AttnMask::Kind::kCausal ? std::min(Tk, mask.q_offset + i0 + nq) : Tk;
      CMap Q(q + static_cast<size_t>(i0) * ldq + off, nq, head_dim, Stride(ldq));
      CMap K(k + off, nk, head_dim, Stride(ldk));
      CMap V(v + off, nk, head_dim, Stride(ldv));
      MMap S(scratch->scores.row(h * Tq + i0), nq, nk, Stride(Tk));
      MMap O(out + static_cast<size_t>(i0) * ldo + off, nq, head_dim, Stride(ldo));
      // Inside the parallel region Eigen runs single-threaded (no nesting).
      if (lazy)
        S.noalias() = Q.lazyProduct(K.transpose()) * scale;
      else
        S.noalias() = (Q * K.transpose()) * scale;
      for (int i = 0; i < nq; ++i) {
        float* srow = &S(i, 0);
        if (mask.kind == AttnMask::Kind::kCausal) {
          for (int j = mask.q_offset + i0 + i + 1; j < nk; ++j) srow[j] = ninf;
        } else if (mask.kind == AttnMask::Kind::kDense) {
          const uint8_t* a = mask.allowed + static_cast<size_t>(i0 + i) * Tk;
          for (int j = 0; j < nk; ++j)
            if (!a[j]) srow[j] = ninf;
        }
        SoftmaxRow(srow, nk);
      }
      if (lazy)
        O.noalias() = S.lazyProduct(V);
      else
        O.noalias() = S * V;
    }
  }
}

Status SelfAttention::Load(const weights::SafeTensors& st, const std::string& prefix, int dim, int heads,
                           bool qkv_bias, GemmPrecision precision) {
  if (heads <= 0 || dim % heads != 0)
    return InvalidArgumentError(prefix + ": dim " + std::to_string(dim) + " not divisible by heads " +
                                   std::to_string(heads));
  dim_ = dim;
  heads_ = heads;
  LAMEM_RETURN_IF_ERROR(qkv_.Load(st, prefix + ".qkv", dim, 3 * dim, qkv_bias, precision));
  LAMEM_RETURN_IF_ERROR(proj_.Load(st, prefix + ".proj", dim, dim, true, precision));
  return Status::Ok();
}

void SelfAttention::Forward(const Mat& x, const AttnMask& mask, const Rope* rope, Mat* y) {
  const int T = x.rows(), dh = dim_ / heads_;
  qkv_.Forward(x, &qkv_out_);
  float* q = qkv_out_.data();
  float* k = q + dim_;
  float* v = q + 2 * dim_;
  if (rope) {
    rope->Apply(q, T, 3 * dim_, heads_, 0);
    rope->Apply(k, T, 3 * dim_, heads_, 0);
  }
  attn_out_.Resize(T, dim_);
  Attend(q, 3 * dim_, k, 3 * dim_, v, 3 * dim_, T, T, heads_, dh, mask, attn_out_.data(), dim_, &scratch_);
  proj_.Forward(attn_out_, y);
}

}  // namespace lamem::nn

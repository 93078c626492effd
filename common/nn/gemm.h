// lamem::nn::DenseWeight: a weight matrix W [out x in] (PyTorch nn.Linear
// layout) and the GEMM y[M x out] = x[M x in] * W^T (+ bias).
//
// With oneDNN (LAMEM_HAVE_DNNL) the weights are reordered once per distinct
// blocked layout into the layout the matmul primitive wants, and the
// primitive for each row count M is built on first use and cached: after
// warm-up a call allocates nothing. Without oneDNN it uses Eigen (OpenMP).
// Optionally the packed copy is bfloat16 (fp32 accumulate): faster, not
// bit-faithful to the fp32 reference.
// Not thread-safe (the per-M cache mutates); one instance per model copy.
#pragma once

#include <memory>

#include "common/nn/mat.h"

namespace lamem::nn {

enum class GemmPrecision { kF32, kBF16 };

// Which backend DenseWeight uses ("onednn" or "eigen").
const char* GemmBackend();

// Whether this CPU and backend run the bf16 GEMM: oneDNN 2.7 has no bf16
// matmul without AVX-512 (it refuses to build the primitive on an AVX2-only
// CPU), and the Eigen backend has none at all. Probed once; thread-safe.
bool Bf16GemmSupported();

class DenseWeight {
 public:
  DenseWeight();
  ~DenseWeight();
  DenseWeight(DenseWeight&&) noexcept;
  DenseWeight& operator=(DenseWeight&&) noexcept;

  // Takes W [out x in]; drops any packed copy. kBF16 where
  // Bf16GemmSupported() is false falls back to kF32 (precision() says which).
  void Set(Mat w, GemmPrecision precision = GemmPrecision::kF32);
  int out() const { return w_.rows(); }
  int in() const { return w_.cols(); }
  const Mat& w() const { return w_; }
  GemmPrecision precision() const { return precision_; }

  // y[M x out] = x[M x in] * W^T + bias (bias may be null; length out).
  // x and y are row-major with leading dims in() and out(); they must not alias.
  void Apply(const float* x, int M, const float* bias, float* y);

 private:
  struct Impl;
  Mat w_;
  GemmPrecision precision_ = GemmPrecision::kF32;
  std::unique_ptr<Impl> impl_;
};

}  // namespace lamem::nn

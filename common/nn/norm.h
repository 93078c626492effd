// LayerNorm (optionally without affine parameters) and RMSNorm (LLaMA),
// row-wise over the last dimension. Forward may run in place (y == &x).
// Keys: LayerNorm <prefix>.weight/.bias when affine; RMSNorm <prefix>.weight.
// Immutable after Load: thread-safe Forward.
#pragma once

#include <string>

#include "common/nn/mat.h"
#include "common/nn/status.h"

namespace lamem::weights { class SafeTensors; }

namespace lamem::nn {

class LayerNorm {
 public:
  // affine=false: y = (x - mean) / sqrt(var + eps), no parameters loaded.
  Status Load(const weights::SafeTensors& st, const std::string& prefix, int dim, bool affine, float eps);
  void Set(int dim, Mat weight, Mat bias, bool affine, float eps);  // tests
  void Forward(const Mat& x, Mat* y) const;
  void ForwardRow(const float* x, float* y) const;
  int dim() const { return dim_; }

 private:
  int dim_ = 0;
  bool affine_ = true;
  float eps_ = 1e-5f;
  Mat w_, b_;
};

class RMSNorm {
 public:
  // y = x / sqrt(mean(x^2) + eps) * weight.
  Status Load(const weights::SafeTensors& st, const std::string& prefix, int dim, float eps);
  void Set(int dim, Mat weight, float eps);  // tests
  void Forward(const Mat& x, Mat* y) const;
  void ForwardRow(const float* x, float* y) const;
  int dim() const { return dim_; }

 private:
  int dim_ = 0;
  float eps_ = 1e-6f;
  Mat w_;
};

}  // namespace lamem::nn

// lamem::nn::Linear: y = x W^T + b, W [out x in] as in torch.nn.Linear
// (state-dict keys <prefix>.weight, <prefix>.bias).
// Not thread-safe (DenseWeight caches primitives); one instance per model copy.
#pragma once

#include <string>

#include "common/nn/gemm.h"
#include "common/nn/mat.h"
#include "common/nn/status.h"

namespace lamem::weights { class SafeTensors; }

namespace lamem::nn {

class Linear {
 public:
  Status Load(const weights::SafeTensors& st, const std::string& prefix, int in, int out, bool bias,
              GemmPrecision precision = GemmPrecision::kF32);
  // For tests and synthetic models: takes W [out x in] and b [1 x out] (b may be empty).
  void Set(Mat w, Mat b, GemmPrecision precision = GemmPrecision::kF32);

  // y resized to [x.rows x out]. x and y must be distinct.
  void Forward(const Mat& x, Mat* y);
  // Raw form: x has M rows of in() floats, y receives M rows of out().
  void Forward(const float* x, int M, float* y);

  int in() const { return w_.in(); }
  int out() const { return w_.out(); }
  bool has_bias() const { return b_.size() != 0; }
  const Mat& weight() const { return w_.w(); }
  const Mat& bias() const { return b_; }
  GemmPrecision precision() const { return w_.precision(); }  // the one in use (see DenseWeight::Set)

 private:
  DenseWeight w_;
  Mat b_;
};

}  // namespace lamem::nn

#include "common/nn/norm.h"

#include <cmath>

#include "common/nn/safetensors.h"

namespace lamem::nn {

Status LayerNorm::Load(const weights::SafeTensors& st, const std::string& prefix, int dim, bool affine,
                       float eps) {
  Mat w, b;
  if (affine) {
    LAMEM_RETURN_IF_ERROR(st.ReadMat(prefix + ".weight", {dim}, &w));
    LAMEM_RETURN_IF_ERROR(st.ReadMat(prefix + ".bias", {dim}, &b));
  }
  Set(dim, std::move(w), std::move(b), affine, eps);
  return Status::Ok();
}

void LayerNorm::Set(int dim, Mat weight, Mat bias, bool affine, float eps) {
  dim_ = dim;
  w_ = std::move(weight);
  b_ = std::move(bias);
  affine_ = affine;
  eps_ = eps;
}

void LayerNorm::ForwardRow(const float* x, float* y) const {
  // Two passes (mean, then centred variance) in double: stable and close to
  // torch's float result for the widths used here.
  double mean = 0;
  for (int i = 0; i < dim_; ++i) mean += x[i];
  mean /= dim_;
  double var = 0;
  for (int i = 0; i < dim_; ++i) {
    double d = x[i] - mean;
    var += d * d;
  }
  var /= dim_;
  const float inv = static_cast<float>(1.0 / std::sqrt(var + eps_));
  const float m = static_cast<float>(mean);
  if (affine_) {
    const float* w = w_.data();
    const float* b = b_.data();
    for (int i = 0; i < dim_; ++i) y[i] = (x[i] - m) * inv * w[i] + b[i];
  } else {
    for (int i = 0; i < dim_; ++i) y[i] = (x[i] - m) * inv;
  }
}

void LayerNorm::Forward(const Mat& x, Mat* y) const {
  if (y != &x) y->Resize(x.rows(), x.cols());
  for (int r = 0; r < x.rows(); ++r) ForwardRow(x.row(r), y->row(r));
}

Status RMSNorm::Load(const weights::SafeTensors& st, const std::string& prefix, int dim, float eps) {
  Mat w;
  LAMEM_RETURN_IF_ERROR(st.ReadMat(prefix + ".weight", {dim}, &w));
  Set(dim, std::move(w), eps);
  return Status::Ok();
}

void RMSNorm::Set(int dim, Mat weight, float eps) {
  dim_ = dim;
  w_ = std::move(weight);
  eps_ = eps;
}

void RMSNorm::ForwardRow(const float* x, float* y) const {
  double ss = 0;
  for (int i = 0; i < dim_; ++i) ss += static_cast<double>(x[i]) * x[i];
  const float inv = static_cast<float>(1.0 / std::sqrt(ss / dim_ + eps_));
  const float* w = w_.data();
  for (int i = 0; i < dim_; ++i) y[i] = w[i] * (x[i] * inv);
}

void RMSNorm::Forward(const Mat& x, Mat* y) const {
  if (y != &x) y->Resize(x.rows(), x.cols());
  for (int r = 0; r < x.rows(); ++r) ForwardRow(x.row(r), y->row(r));
}

}  // namespace lamem::nn

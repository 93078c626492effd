#include "common/nn/linear.h"

#include "common/nn/safetensors.h"

namespace lamem::nn {

Status Linear::Load(const weights::SafeTensors& st, const std::string& prefix, int in, int out, bool bias,
                    GemmPrecision precision) {
  Mat w;
  LAMEM_RETURN_IF_ERROR(st.ReadMat(prefix + ".weight", {out, in}, &w));
  Mat b;
  if (bias) LAMEM_RETURN_IF_ERROR(st.ReadMat(prefix + ".bias", {out}, &b));
  w_.Set(std::move(w), precision);
  b_ = std::move(b);
  return Status::Ok();
}

void Linear::Set(Mat w, Mat b, GemmPrecision precision) {
  w_.Set(std::move(w), precision);
  b_ = std::move(b);
}

void Linear::Forward(const Mat& x, Mat* y) {
  y->Resize(x.rows(), out());
  Forward(x.data(), x.rows(), y->data());
}

void Linear::Forward(const float* x, int M, float* y) {
  w_.Apply(x, M, b_.size() ? b_.data() : nullptr, y);
}

}  // namespace lamem::nn

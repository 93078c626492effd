#include "common/service/tensor_mat.h"

#include <cstring>

namespace lamem::service {

void TensorToMat(const Tensor& t, nn::Mat* out) {
  const int rows = static_cast<int>(t.shape.at(0)), cols = static_cast<int>(t.shape.at(1));
  out->Resize(rows, cols);
  if (t.dtype == DType::kF32) {
    std::memcpy(out->data(), t.data.data(), out->size() * sizeof(float));
    return;
  }
  const auto* h = reinterpret_cast<const uint16_t*>(t.data.data());
  float* d = out->data();
  for (size_t i = 0; i < out->size(); ++i) d[i] = t.dtype == DType::kF16 ? HalfToFloat(h[i]) : BFloat16ToFloat(h[i]);
}

Tensor MatToTensor(const nn::Mat& m) {
  Tensor t = Tensor::Zeros(DType::kF32, {static_cast<uint32_t>(m.rows()), static_cast<uint32_t>(m.cols())});
  if (m.size()) std::memcpy(t.data.data(), m.data(), m.size() * sizeof(float));
  return t;
}

}  // namespace lamem::service

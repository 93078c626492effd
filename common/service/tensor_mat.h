// Conversions between wire tensors (lamem::Tensor, any float dtype) and the
// engine's activation matrices (nn::Mat, float32). Callers validate shapes
// first (common/validate.h); these only convert.
#pragma once

#include "common/nn/mat.h"
#include "common/tensor.h"

namespace lamem::service {

// A rank-2 float tensor [rows x cols] -> Mat (f16/bf16 widened to f32).
void TensorToMat(const Tensor& t, nn::Mat* out);
// Mat -> float32 tensor [rows x cols].
Tensor MatToTensor(const nn::Mat& m);

}  // namespace lamem::service

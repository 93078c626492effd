#include "common/nn/activations.h"

#include "common/nn/fast_math.h"

#include <cmath>
#include <limits>

namespace lamem::nn {

void GeluErf(float* x, size_t n) {
  for (size_t i = 0; i < n; ++i) x[i] = 0.5f * x[i] * (1.0f + std::erf(x[i] * 0.70710678118654752f));
}

void GeluTanh(float* x, size_t n) {
  const float k = 0.7978845608028654f;  // sqrt(2/pi)
  for (size_t i = 0; i < n; ++i) {
    const float v = x[i];
    // tanh(u) = 1 - 2 / (e^{2u} + 1)
    const float u = k * (v + 0.044715f * v * v * v);
    x[i] = 0.5f * v * (2.0f - 2.0f / (FastExp(2.0f * u) + 1.0f));
  }
}

void Silu(float* x, size_t n) {
  for (size_t i = 0; i < n; ++i) x[i] = x[i] / (1.0f + FastExp(-x[i]));
}

void SoftmaxRow(float* x, int n) {
  float m = -std::numeric_limits<float>::infinity();
  for (int i = 0; i < n; ++i) m = x[i] > m ? x[i] : m;
  if (m == -std::numeric_limits<float>::infinity()) {
    for (int i = 0; i < n; ++i) x[i] = 0.f;
    return;
  }
  float s = 0.f;
  for (int i = 0; i < n; ++i) {
    x[i] = FastExp(x[i] - m);
    s += x[i];
  }
  const float inv = 1.0f / s;
  for (int i = 0; i < n; ++i) x[i] *= inv;
}

}  // namespace lamem::nn

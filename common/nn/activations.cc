#include "common/nn/activations.h"

#include "common/nn/fast_math.h"

#include <cmath>
#include <limits>

namespace lamem::nn {

void GeluErf(float* x, size_t n) {
  for (size_t i = 0; i < n; ++i) x[i] = 0.5f * x[i] * (1.0f + FastErf(x[i] * 0.70710678118654752f));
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

namespace {
// 16 independent lanes so the reductions vectorise without -ffast-math.
constexpr int kLanes = 16;

float RowMax(const float* x, int n) {
  float acc[kLanes];
  for (int j = 0; j < kLanes; ++j) acc[j] = -std::numeric_limits<float>::infinity();
  int i = 0;
  for (; i + kLanes <= n; i += kLanes)
    for (int j = 0; j < kLanes; ++j) acc[j] = x[i + j] > acc[j] ? x[i + j] : acc[j];
  float m = -std::numeric_limits<float>::infinity();
  for (int j = 0; j < kLanes; ++j) m = acc[j] > m ? acc[j] : m;
  for (; i < n; ++i) m = x[i] > m ? x[i] : m;
  return m;
}

float RowSum(const float* x, int n) {
  float acc[kLanes] = {0.f};
  int i = 0;
  for (; i + kLanes <= n; i += kLanes)
    for (int j = 0; j < kLanes; ++j) acc[j] += x[i + j];
  float s = 0.f;
  for (int j = 0; j < kLanes; ++j) s += acc[j];
  for (; i < n; ++i) s += x[i];
  return s;
}
}  // namespace

void SoftmaxRow(float* x, int n) {
  const float m = RowMax(x, n);
  if (m == -std::numeric_limits<float>::infinity()) {
    for (int i = 0; i < n; ++i) x[i] = 0.f;
    return;
  }
  for (int i = 0; i < n; ++i) x[i] = FastExp(x[i] - m);
  const float inv = 1.0f / RowSum(x, n);
  for (int i = 0; i < n; ++i) x[i] *= inv;
}

}  // namespace lamem::nn

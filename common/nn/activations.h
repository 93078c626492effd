// Element-wise activations (in place) and a row softmax. Pure functions:
// thread-safe. GeluErf is torch's default nn.GELU(); GeluTanh is
// nn.GELU(approximate="tanh") (DiT MLP); Silu is LLaMA's SwiGLU gate.
#pragma once

#include "common/nn/mat.h"

namespace lamem::nn {

void GeluErf(float* x, size_t n);
void GeluTanh(float* x, size_t n);
void Silu(float* x, size_t n);
inline void GeluErf(Mat* m) { GeluErf(m->data(), m->size()); }
inline void GeluTanh(Mat* m) { GeluTanh(m->data(), m->size()); }
inline void Silu(Mat* m) { Silu(m->data(), m->size()); }

// Softmax over x[0..n) in place (max-subtracted). Entries equal to -inf get
// probability 0; a row that is all -inf becomes all zeros (not NaN).
void SoftmaxRow(float* x, int n);

}  // namespace lamem::nn

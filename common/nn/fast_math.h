// Vectorisable float exp (and erf, below) for the engine's hot loops (softmax, SiLU/SwiGLU,
// GELU-tanh): Cody-Waite range reduction x = n ln2 + r, a degree-6
// polynomial for e^r and 2^n built in the exponent bits. Relative error
// about 2 ulp over [-87, 88] (the fixtures' 1e-4 parity is unaffected);
// x < -87.3 (including -inf) gives exactly 0, x > 88.7 gives +inf. Plain
// arithmetic only, so GCC turns loops of it into AVX-512 code.
// Pure functions: thread-safe.
#pragma once

#include <cstdint>

namespace lamem::nn {

inline float FastExp(float x) {
  const float kLog2e = 1.44269504088896341f;
  const float kLn2Hi = 0.693359375f, kLn2Lo = -2.12194440e-4f;
  const float xc = x < -87.3f ? -87.3f : (x > 88.7f ? 88.7f : x);
  // Round to nearest with the 1.5 * 2^23 trick (floorf blocks vectorisation).
  const float kRound = 12582912.0f;
  const float n = (xc * kLog2e + kRound) - kRound;
  const float r = (xc - n * kLn2Hi) - n * kLn2Lo;
  // e^r on |r| <= ln2/2 (Cephes expf coefficients).
  float p = 1.9875691500e-4f;
  p = p * r + 1.3981999507e-3f;
  p = p * r + 8.3334519073e-3f;
  p = p * r + 4.1665795894e-2f;
  p = p * r + 1.6666665459e-1f;
  p = p * r + 5.0000001201e-1f;
  p = p * r * r + r + 1.0f;
  const float scale = __builtin_bit_cast(float, (static_cast<int32_t>(n) + 127) << 23);
  const float y = p * scale;
  return x < -87.3f ? 0.0f : (x > 88.7f ? __builtin_inff() : y);
}

// erf by Abramowitz & Stegun 7.1.26 (absolute error 1.5e-7, ~4e-7 in float), odd
// symmetry; vectorisable like FastExp. Used by the exact-GELU activation.
inline float FastErf(float x) {
  const float ax = x < 0.f ? -x : x;
  const float t = 1.0f / (1.0f + 0.3275911f * ax);
  float p = 1.061405429f;
  p = p * t - 1.453152027f;
  p = p * t + 1.421413741f;
  p = p * t - 0.284496736f;
  p = p * t + 0.254829592f;
  const float y = 1.0f - p * t * FastExp(-ax * ax);
  return x < 0.f ? -y : y;
}

}  // namespace lamem::nn

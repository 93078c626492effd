#include "services/action_expert/prng.h"

#include <cmath>

namespace lamem::action_expert {

void GaussianNoise(uint64_t seed, size_t n, float* out) {
  SplitMix64 g(seed);
  const double two_pi = 2.0 * M_PI;
  for (size_t i = 0; i < n; i += 2) {
    const double u1 = g.Uniform(), u2 = g.Uniform();
    const double r = std::sqrt(-2.0 * std::log(u1));
    out[i] = static_cast<float>(r * std::cos(two_pi * u2));
    if (i + 1 < n) out[i + 1] = static_cast<float>(r * std::sin(two_pi * u2));
  }
}

}  // namespace lamem::action_expert

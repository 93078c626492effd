// lamem::action_expert noise: the seeded generator whose seed travels with
// each request, so the C++ engine and the Python reference
// (training/lamem_ref/prng.py) draw bit-identical initial noise.
//
// splitmix64 words; uniform u = ((w >> 11) + 1) * 2^-53 in (0, 1];
// Box-Muller pairs z0 = r cos(2 pi u2), z1 = r sin(2 pi u2), r = sqrt(-2 ln u1),
// computed in double and rounded to float. A SplitMix64 is a value type:
// one per request (not shared between threads).
#pragma once

#include <cstddef>
#include <cstdint>

namespace lamem::action_expert {

class SplitMix64 {
 public:
  explicit SplitMix64(uint64_t seed) : state_(seed) {}
  uint64_t Next() {
    uint64_t z = (state_ += 0x9E3779B97F4A7C15ull);
    z = (z ^ (z >> 30)) * 0xBF58476D1CE4E5B9ull;
    z = (z ^ (z >> 27)) * 0x94D049BB133111EBull;
    return z ^ (z >> 31);
  }
  double Uniform() { return static_cast<double>((Next() >> 11) + 1) * (1.0 / 9007199254740992.0); }

 private:
  uint64_t state_;
};

// Fills out[0..n) with standard normal floats drawn from `seed`.
void GaussianNoise(uint64_t seed, size_t n, float* out);

}  // namespace lamem::action_expert

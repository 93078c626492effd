// Rng: a small, portable, seeded generator (SplitMix64) so a seed gives the
// same layout with any standard library (std:: distributions are
// implementation-defined). Value type; not thread-safe.
#pragma once

#include <cmath>
#include <cstdint>

namespace lamem::tabletop {

class Rng {
 public:
  explicit Rng(uint64_t seed) : state_(seed) {}
  // Two seeds -> one stream (e.g. episode seed + purpose).
  Rng(uint64_t seed, uint64_t stream) : state_(Mix(seed ^ Mix(stream + 0x51ed27u))) {}

  uint64_t Next() {
    state_ += 0x9e3779b97f4a7c15ull;
    return Mix(state_);
  }
  double Uniform() { return static_cast<double>(Next() >> 11) * (1.0 / 9007199254740992.0); }
  float Uniform(float lo, float hi) { return lo + static_cast<float>(Uniform()) * (hi - lo); }
  int Int(int n) { return static_cast<int>(Uniform() * n) % n; }  // [0, n)
  float Normal() {  // Box-Muller
    double u = Uniform(), v = Uniform();
    if (u < 1e-300) u = 1e-300;
    return static_cast<float>(std::sqrt(-2.0 * std::log(u)) * std::cos(6.283185307179586 * v));
  }

  static uint64_t Mix(uint64_t x) {
    x = (x ^ (x >> 30)) * 0xbf58476d1ce4e5b9ull;
    x = (x ^ (x >> 27)) * 0x94d049bb133111ebull;
    return x ^ (x >> 31);
  }

 private:
  uint64_t state_;
};

}  // namespace lamem::tabletop

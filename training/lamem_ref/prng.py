"""The request-seeded noise generator shared bit-for-bit with C++
(services/action_expert/prng.h).

splitmix64 (Steele, Lea, Flood 2014) gives 64-bit words; a uniform in (0, 1]
is ((w >> 11) + 1) * 2^-53; Box-Muller turns two uniforms (u1, u2) into
z0 = r cos(2 pi u2), z1 = r sin(2 pi u2), r = sqrt(-2 ln u1), emitted in
that order, computed in float64 (glibc libm on both sides) and rounded to
float32.
"""

import math

import torch

_MASK = (1 << 64) - 1


class SplitMix64:
    def __init__(self, seed):
        self.state = seed & _MASK

    def next_u64(self):
        self.state = (self.state + 0x9E3779B97F4A7C15) & _MASK
        z = self.state
        z = ((z ^ (z >> 30)) * 0xBF58476D1CE4E5B9) & _MASK
        z = ((z ^ (z >> 27)) * 0x94D049BB133111EB) & _MASK
        return z ^ (z >> 31)

    def uniform(self):
        return ((self.next_u64() >> 11) + 1) * (1.0 / 9007199254740992.0)


def gaussian(seed, n):
    """n standard normal float32 values from `seed` (a list of floats)."""
    g = SplitMix64(seed)
    out = []
    while len(out) < n:
        u1, u2 = g.uniform(), g.uniform()
        r = math.sqrt(-2.0 * math.log(u1))
        out.append(r * math.cos(2.0 * math.pi * u2))
        out.append(r * math.sin(2.0 * math.pi * u2))
    return out[:n]


def gaussian_tensor(seed, shape):
    n = 1
    for d in shape:
        n *= d
    return torch.tensor(gaussian(seed, n), dtype=torch.float32).reshape(shape)

// Deterministic, non-trivial sample messages for transport tests: every field
// set from `seed`, and the main payload (image or first tensor) of about
// `payload_bytes` bytes. Equal arguments give equal messages.
#pragma once

#include <cstddef>
#include <cstdint>

#include "common/messages.h"

namespace lamem::testing {

template <class T>
T MakeSample(uint64_t seed, size_t payload_bytes);

// A float32 tensor [rows x cols] with values derived from seed.
Tensor MakeTensor(uint64_t seed, uint32_t rows, uint32_t cols);

}  // namespace lamem::testing

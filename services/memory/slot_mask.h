// The slot attention mask shared by the query builder B (eq. 6) and the
// memory formers F_v / F_c (eq. 8), over a sequence [context; slots]:
// slot rows attend to every row, context rows attend only to context rows,
// so "the original hidden states are not perturbed by the query slots".
// Pure function: thread-safe.
#pragma once

#include <cstdint>
#include <vector>

namespace lamem::memory {

// Fills `allowed` (resized to n*n, n = n_ctx + n_slots, row-major) for
// nn::AttnMask::Dense: allowed[i*n + j] = 1 when row i may attend row j.
// Reuses the vector's capacity (no allocation once it is large enough).
void BuildSlotMask(int n_ctx, int n_slots, std::vector<uint8_t>* allowed);

}  // namespace lamem::memory

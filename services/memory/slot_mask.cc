#include "services/memory/slot_mask.h"

#include <algorithm>

namespace lamem::memory {

void BuildSlotMask(int n_ctx, int n_slots, std::vector<uint8_t>* allowed) {
  const size_t n = static_cast<size_t>(n_ctx) + n_slots;
  allowed->resize(n * n);
  uint8_t* a = allowed->data();
  for (size_t i = 0; i < n; ++i) {
    uint8_t* row = a + i * n;
    if (i < static_cast<size_t>(n_ctx)) {
      std::fill(row, row + n_ctx, uint8_t{1});
      std::fill(row + n_ctx, row + n, uint8_t{0});
    } else {
      std::fill(row, row + n, uint8_t{1});
    }
  }
}

}  // namespace lamem::memory

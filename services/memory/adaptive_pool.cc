#include "services/memory/adaptive_pool.h"

#include <algorithm>

namespace lamem::memory {

void AdaptiveAvgPoolGrid(const float* x, int grid_in, int dim, int grid_out, float* y) {
  for (int oy = 0; oy < grid_out; ++oy) {
    const int y0 = oy * grid_in / grid_out;
    const int y1 = ((oy + 1) * grid_in + grid_out - 1) / grid_out;
    for (int ox = 0; ox < grid_out; ++ox) {
      const int x0 = ox * grid_in / grid_out;
      const int x1 = ((ox + 1) * grid_in + grid_out - 1) / grid_out;
      float* out = y + static_cast<size_t>(oy * grid_out + ox) * dim;
      std::fill(out, out + dim, 0.0f);
      // Same order as torch's CPU kernel: sum the window row by row, then divide.
      for (int r = y0; r < y1; ++r)
        for (int c = x0; c < x1; ++c) {
          const float* in = x + static_cast<size_t>(r * grid_in + c) * dim;
          for (int k = 0; k < dim; ++k) out[k] += in[k];
        }
      const float n = static_cast<float>((y1 - y0) * (x1 - x0));
      for (int k = 0; k < dim; ++k) out[k] /= n;
    }
  }
}

}  // namespace lamem::memory

// Adaptive average pooling of a square token grid, with PyTorch's
// adaptive_avg_pool2d windows exactly: output cell i of n_out along an axis
// of n_in averages input indices [floor(i*n_in/n_out), ceil((i+1)*n_in/n_out)).
// Windows overlap when n_out does not divide n_in. Used by the curator's
// C_s (eq. 3) to bring X_t's sqrt(N_i)^2 patch grid to sqrt(N_s)^2 tokens.
// Pure function: thread-safe.
#pragma once

namespace lamem::memory {

// x: grid_in*grid_in tokens of `dim` floats in raster order (token r*grid_in+c),
// y: grid_out*grid_out tokens likewise. Requires 1 <= grid_out <= grid_in.
void AdaptiveAvgPoolGrid(const float* x, int grid_in, int dim, int grid_out, float* y);

}  // namespace lamem::memory

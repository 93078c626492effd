// Thread count of the engine's parallel regions (oneDNN GEMMs and attention
// heads, both OpenMP). Several engine processes sharing 2 cores contend
// badly with spinning OpenMP barriers: give each 1 thread there (or run with
// OMP_WAIT_POLICY=passive); one process alone on the machine: 2.
// Process-wide; call before the first forward pass.
#pragma once

namespace lamem::nn {

void SetNumThreads(int n);
int NumThreads();

}  // namespace lamem::nn

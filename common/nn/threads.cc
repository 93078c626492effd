#include "common/nn/threads.h"

#include <omp.h>

namespace lamem::nn {

void SetNumThreads(int n) { omp_set_num_threads(n > 0 ? n : 1); }
int NumThreads() { return omp_get_max_threads(); }

}  // namespace lamem::nn

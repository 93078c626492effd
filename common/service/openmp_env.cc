#include "common/service/openmp_env.h"

#include <unistd.h>

#include <cstdlib>

namespace lamem::service {

void EnsurePassiveOpenMP(char** argv) {
  if (std::getenv("OMP_WAIT_POLICY") != nullptr) return;
  ::setenv("OMP_WAIT_POLICY", "passive", 1);
  ::execv("/proc/self/exe", argv);
  // exec failed: carry on with the default policy (only slower).
}

}  // namespace lamem::service

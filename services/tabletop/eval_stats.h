// Evaluation statistics: success rate with a 95% Wilson score interval
// (well-behaved at 0/N and N/N, unlike the normal approximation).
// Pure functions; thread-safe.
#pragma once

#include <utility>

namespace lamem::tabletop {

// [lo, hi] of the 95% Wilson interval for k successes in n trials.
std::pair<double, double> Wilson95(int k, int n);

}  // namespace lamem::tabletop

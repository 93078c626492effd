#include "services/memory/time_code.h"

#include <cmath>
#include <vector>

namespace lamem::memory {

void TimeCode(int32_t first, int32_t last, float scale, int dim, float* out) {
  const int half = dim / 2;
  const double mid = 0.5 * (static_cast<double>(first) + static_cast<double>(last));
  for (int j = 0; j < half; ++j) {
    const double f = std::exp(-std::log(1000.0) * static_cast<double>(j) / half);
    const double a = mid * f;
    out[j] = static_cast<float>(scale * std::sin(a));
    out[half + j] = static_cast<float>(scale * std::cos(a));
  }
}

void AddTimeCode(int32_t first, int32_t last, float scale, int dim, int rows, const float* value, float* out) {
  thread_local std::vector<float> code;
  code.resize(static_cast<size_t>(dim));
  TimeCode(first, last, scale, dim, code.data());
  for (int r = 0; r < rows; ++r)
    for (int c = 0; c < dim; ++c) out[static_cast<size_t>(r) * dim + c] = value[static_cast<size_t>(r) * dim + c] + code[c];
}

}  // namespace lamem::memory

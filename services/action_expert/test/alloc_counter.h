// Test helper: counts global operator new calls, to check that a
// steady-state step allocates no buffers (they are reused). With the Eigen
// backend a step makes no allocation at all; oneDNN's primitive execute
// builds a small argument map per call (a few tiny nodes) which the tests
// tolerate as long as the count is the same for every step. Include in
// exactly one translation unit of a test binary.
#pragma once

#include <gtest/gtest.h>

#include <atomic>
#include <cstdlib>
#include <new>

#include <cstring>

#include "common/nn/gemm.h"

namespace lamem::testing {
inline std::atomic<long> g_news{0};
// Allocations made by f(); f is run three times (warm-up, then two
// measured steps) and the two measured counts must agree.
template <class F>
long StepAllocations(F&& f) {
  f();
  long a = g_news.load();
  f();
  long b = g_news.load();
  f();
  long c = g_news.load();
  EXPECT_EQ(b - a, c - b) << "allocations differ between steady-state steps";
  if (std::strcmp(nn::GemmBackend(), "eigen") == 0) EXPECT_EQ(c - b, 0);
  return c - b;
}
}  // namespace lamem::testing

void* operator new(std::size_t n) {
  lamem::testing::g_news.fetch_add(1, std::memory_order_relaxed);
  if (void* p = std::malloc(n ? n : 1)) return p;
  throw std::bad_alloc();
}
void operator delete(void* p) noexcept { std::free(p); }
void operator delete(void* p, std::size_t) noexcept { std::free(p); }

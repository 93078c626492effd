#include "common/nn/mat.h"

#include <cmath>
#include <cstdlib>
#include <cstring>
#include <limits>
#include <new>

namespace lamem::nn {

void Mat::Free::operator()(float* p) const { std::free(p); }

Mat::Mat(int rows, int cols) {
  Resize(rows, cols);
  SetZero();
}

Mat::Mat(const Mat& o) { *this = o; }

Mat& Mat::operator=(const Mat& o) {
  if (this == &o) return *this;
  Resize(o.rows_, o.cols_);
  if (size()) std::memcpy(data(), o.data(), size() * sizeof(float));
  return *this;
}

void Mat::Resize(int rows, int cols) {
  if (rows < 0 || cols < 0) throw std::bad_array_new_length();
  size_t need = static_cast<size_t>(rows) * cols;
  if (need > cap_) {
    // Round up to 64 bytes for aligned_alloc and AVX-512 loads.
    size_t bytes = ((need * sizeof(float) + 63) / 64) * 64;
    float* p = static_cast<float*>(std::aligned_alloc(64, bytes));
    if (!p) throw std::bad_alloc();
    buf_.reset(p);
    cap_ = bytes / sizeof(float);
  }
  rows_ = rows;
  cols_ = cols;
}

void Mat::SetZero() {
  if (size()) std::memset(data(), 0, size() * sizeof(float));
}

void Mat::CopyRowsFrom(const Mat& src, int src_row, int n, int dst_row) {
  if (n <= 0) return;
  std::memcpy(row(dst_row), src.row(src_row), static_cast<size_t>(n) * cols_ * sizeof(float));
}

float MaxAbsDiff(const Mat& a, const Mat& b) {
  if (a.rows() != b.rows() || a.cols() != b.cols()) return std::numeric_limits<float>::infinity();
  float m = 0.f;
  for (size_t i = 0; i < a.size(); ++i) {
    float d = std::fabs(a.data()[i] - b.data()[i]);
    if (!(d <= m)) m = d;  // NaN propagates as a large error
  }
  return m;
}

}  // namespace lamem::nn

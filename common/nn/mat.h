// lamem::nn::Mat: a dense row-major float32 matrix [rows x cols], 64-byte
// aligned, the activation buffer of every module.
//
// Resize() keeps the allocation when the new size fits the capacity, so a
// module that owns its scratch Mats allocates only on its first call (a
// steady-state step allocates nothing). Contents after Resize are
// unspecified unless stated. Copy = deep copy. Not thread-safe.
#pragma once

#include <cstddef>
#include <cstdint>
#include <memory>

namespace lamem::nn {

class Mat {
 public:
  Mat() = default;
  Mat(int rows, int cols);  // zero-filled
  Mat(const Mat& o);
  Mat& operator=(const Mat& o);
  Mat(Mat&&) noexcept = default;
  Mat& operator=(Mat&&) noexcept = default;

  // Sets the shape; reallocates only when rows*cols exceeds capacity.
  void Resize(int rows, int cols);
  void SetZero();
  // Copies `n` rows of `src` (same cols) into rows [dst_row, dst_row+n).
  void CopyRowsFrom(const Mat& src, int src_row, int n, int dst_row);

  int rows() const { return rows_; }
  int cols() const { return cols_; }
  size_t size() const { return static_cast<size_t>(rows_) * cols_; }
  size_t capacity() const { return cap_; }
  float* data() { return buf_.get(); }
  const float* data() const { return buf_.get(); }
  float* row(int r) { return buf_.get() + static_cast<size_t>(r) * cols_; }
  const float* row(int r) const { return buf_.get() + static_cast<size_t>(r) * cols_; }
  float& at(int r, int c) { return row(r)[c]; }
  float at(int r, int c) const { return row(r)[c]; }

 private:
  struct Free { void operator()(float* p) const; };
  std::unique_ptr<float[], Free> buf_;
  size_t cap_ = 0;
  int rows_ = 0, cols_ = 0;
};

// Largest |a-b| over all elements; +inf when shapes differ.
float MaxAbsDiff(const Mat& a, const Mat& b);

}  // namespace lamem::nn

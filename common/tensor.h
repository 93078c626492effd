// lamem::Tensor: the dense, row-major tensor every message carries.
//
// A Tensor owns its bytes (std::vector<uint8_t>); copying one copies the
// payload. Payloads are little-endian. float16 and bfloat16 are storage
// formats only: convert to float32 with ToFloat32() before computing.
// Not thread-safe: treat a Tensor like any value type.
#pragma once

#include <cstddef>
#include <cstdint>
#include <string>
#include <vector>

namespace lamem {

enum class DType : uint8_t { kF32 = 0, kF16 = 1, kBF16 = 2, kU8 = 3, kI32 = 4 };

// Bytes per element, or 0 for a code that is not a known dtype.
size_t ItemSize(DType dtype);
bool IsKnownDType(uint8_t code);
const char* DTypeName(DType dtype);

struct Tensor {
  DType dtype = DType::kF32;
  std::vector<uint32_t> shape;
  std::vector<uint8_t> data;

  // Product of the dims (1 for a scalar, i.e. empty shape). Saturates at
  // SIZE_MAX instead of overflowing so a hostile shape cannot wrap around.
  size_t NumElements() const;
  // True when data.size() == NumElements() * ItemSize(dtype).
  bool ConsistentSize() const;
  std::string ShapeString() const;  // e.g. "[16,7]"

  // Typed views; valid only when dtype matches (checked by assert in debug).
  const float* f32() const { return reinterpret_cast<const float*>(data.data()); }
  float* f32() { return reinterpret_cast<float*>(data.data()); }

  static Tensor F32(std::vector<uint32_t> shape, const float* values = nullptr);
  static Tensor Zeros(DType dtype, std::vector<uint32_t> shape);

  // Converts any floating dtype to a new float32 tensor (copy for f32).
  Tensor ToFloat32() const;
  // Converts a float32 tensor to f16 or bf16 (round to nearest even).
  Tensor ToDType(DType target) const;

  bool operator==(const Tensor& o) const {
    return dtype == o.dtype && shape == o.shape && data == o.data;
  }
};

// IEEE half and bfloat16 conversions (round to nearest even, NaN preserved).
uint16_t FloatToHalf(float f);
float HalfToFloat(uint16_t h);
uint16_t FloatToBFloat16(float f);
float BFloat16ToFloat(uint16_t b);

}  // namespace lamem

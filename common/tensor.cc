#include "common/tensor.h"

#include <cstring>
#include <limits>
#include <stdexcept>

namespace lamem {

size_t ItemSize(DType dtype) {
  switch (dtype) {
    case DType::kF32: return 4;
    case DType::kF16: return 2;
    case DType::kBF16: return 2;
    case DType::kU8: return 1;
    case DType::kI32: return 4;
  }
  return 0;
}

bool IsKnownDType(uint8_t code) { return code <= static_cast<uint8_t>(DType::kI32); }

const char* DTypeName(DType dtype) {
  switch (dtype) {
    case DType::kF32: return "float32";
    case DType::kF16: return "float16";
    case DType::kBF16: return "bfloat16";
    case DType::kU8: return "uint8";
    case DType::kI32: return "int32";
  }
  return "unknown";
}

size_t Tensor::NumElements() const {
  size_t n = 1;
  for (uint32_t d : shape) {
    if (d != 0 && n > std::numeric_limits<size_t>::max() / d) return std::numeric_limits<size_t>::max();
    n *= d;
  }
  return n;
}

bool Tensor::ConsistentSize() const {
  size_t item = ItemSize(dtype);
  if (item == 0) return false;
  size_t n = NumElements();
  if (n > std::numeric_limits<size_t>::max() / item) return false;
  return data.size() == n * item;
}

std::string Tensor::ShapeString() const {
  std::string s = "[";
  for (size_t i = 0; i < shape.size(); ++i) {
    if (i) s += ",";
    s += std::to_string(shape[i]);
  }
  return s + "]";
}

Tensor Tensor::F32(std::vector<uint32_t> shape, const float* values) {
  Tensor t = Zeros(DType::kF32, std::move(shape));
  if (values) std::memcpy(t.data.data(), values, t.data.size());
  return t;
}

Tensor Tensor::Zeros(DType dtype, std::vector<uint32_t> shape) {
  Tensor t;
  t.dtype = dtype;
  t.shape = std::move(shape);
  t.data.assign(t.NumElements() * ItemSize(dtype), 0);
  return t;
}

Tensor Tensor::ToFloat32() const {
  if (dtype == DType::kF32) return *this;
  Tensor out = Zeros(DType::kF32, shape);
  const size_t n = NumElements();
  float* dst = out.f32();
  const auto* src16 = reinterpret_cast<const uint16_t*>(data.data());
  switch (dtype) {
    case DType::kF16:
      for (size_t i = 0; i < n; ++i) dst[i] = HalfToFloat(src16[i]);
      break;
    case DType::kBF16:
      for (size_t i = 0; i < n; ++i) dst[i] = BFloat16ToFloat(src16[i]);
      break;
    default:
      throw std::invalid_argument(std::string("ToFloat32: not a floating dtype: ") + DTypeName(dtype));
  }
  return out;
}

Tensor Tensor::ToDType(DType target) const {
  if (dtype != DType::kF32) throw std::invalid_argument("ToDType: source must be float32");
  if (target == DType::kF32) return *this;
  Tensor out = Zeros(target, shape);
  const size_t n = NumElements();
  auto* dst = reinterpret_cast<uint16_t*>(out.data.data());
  const float* src = f32();
  switch (target) {
    case DType::kF16:
      for (size_t i = 0; i < n; ++i) dst[i] = FloatToHalf(src[i]);
      break;
    case DType::kBF16:
      for (size_t i = 0; i < n; ++i) dst[i] = FloatToBFloat16(src[i]);
      break;
    default:
      throw std::invalid_argument(std::string("ToDType: unsupported target ") + DTypeName(target));
  }
  return out;
}

static uint32_t Bits(float f) { uint32_t u; std::memcpy(&u, &f, 4); return u; }
static float FromBits(uint32_t u) { float f; std::memcpy(&f, &u, 4); return f; }

uint16_t FloatToBFloat16(float f) {
  uint32_t u = Bits(f);
  if ((u & 0x7fffffffu) > 0x7f800000u) return static_cast<uint16_t>((u >> 16) | 0x40);  // quiet NaN
  u += 0x7fffu + ((u >> 16) & 1u);  // round to nearest even
  return static_cast<uint16_t>(u >> 16);
}

float BFloat16ToFloat(uint16_t b) { return FromBits(static_cast<uint32_t>(b) << 16); }

uint16_t FloatToHalf(float f) {
  uint32_t u = Bits(f);
  uint32_t sign = (u >> 16) & 0x8000u;
  uint32_t absu = u & 0x7fffffffu;
  if (absu > 0x7f800000u) return static_cast<uint16_t>(sign | 0x7e00u);          // NaN
  if (absu >= 0x477ff000u) return static_cast<uint16_t>(sign | 0x7c00u);         // overflow -> Inf
  if (absu < 0x38800000u) {                                                     // subnormal or zero
    // Scale into the subnormal range and let the FPU round (nearest even).
    float a = FromBits(absu) * 16777216.0f;  // 2^24: one half subnormal ulp == 1.0
    uint32_t m = static_cast<uint32_t>(a);
    float rem = a - static_cast<float>(m);
    if (rem > 0.5f || (rem == 0.5f && (m & 1u))) ++m;
    return static_cast<uint16_t>(sign | m);
  }
  uint32_t mant = absu & 0x7fffffu;
  uint32_t exp = (absu >> 23) - 112;
  uint32_t h = (exp << 10) | (mant >> 13);
  uint32_t rest = mant & 0x1fffu;
  if (rest > 0x1000u || (rest == 0x1000u && (h & 1u))) ++h;  // may carry into exponent: correct
  return static_cast<uint16_t>(sign | h);
}

float HalfToFloat(uint16_t h) {
  uint32_t sign = static_cast<uint32_t>(h & 0x8000u) << 16;
  uint32_t exp = (h >> 10) & 0x1fu;
  uint32_t mant = h & 0x3ffu;
  if (exp == 0) {
    float v = static_cast<float>(mant) / 16777216.0f;  // mant * 2^-24
    return sign ? -v : v;
  }
  if (exp == 31) return FromBits(sign | 0x7f800000u | (mant << 13));
  return FromBits(sign | ((exp + 112) << 23) | (mant << 13));
}

}  // namespace lamem

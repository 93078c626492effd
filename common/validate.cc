#include "common/validate.h"

#include "common/image_header.h"

#include <cmath>
#include <cstring>

namespace lamem {
namespace {

std::string DimsString(const std::vector<int64_t>& dims) {
  std::string s = "[";
  for (size_t i = 0; i < dims.size(); ++i) {
    if (i) s += ",";
    s += dims[i] == TensorSpec::kAnyDim ? "*" : std::to_string(dims[i]);
  }
  return s + "]";
}

bool IsFloat(DType d) { return d == DType::kF32 || d == DType::kF16 || d == DType::kBF16; }

}  // namespace

bool AllFinite(const Tensor& t, size_t* first_bad) {
  const size_t n = std::min(t.NumElements(), t.data.size() / std::max<size_t>(1, ItemSize(t.dtype)));
  auto report = [&](size_t i) {
    if (first_bad) *first_bad = i;
    return false;
  };
  switch (t.dtype) {
    case DType::kF32: {
      // Exponent bits all ones <=> NaN or Inf; integer test avoids FP traps and -ffast-math surprises.
      const uint8_t* p = t.data.data();
      for (size_t i = 0; i < n; ++i) {
        uint32_t u;
        std::memcpy(&u, p + 4 * i, 4);
        if ((u & 0x7f800000u) == 0x7f800000u) return report(i);
      }
      return true;
    }
    case DType::kF16:
    case DType::kBF16: {
      const uint16_t mask = t.dtype == DType::kF16 ? 0x7c00u : 0x7f80u;
      const uint8_t* p = t.data.data();
      for (size_t i = 0; i < n; ++i) {
        uint16_t u;
        std::memcpy(&u, p + 2 * i, 2);
        if ((u & mask) == mask) return report(i);
      }
      return true;
    }
    default:
      return true;
  }
}

Status ValidateTensor(const Tensor& t, const TensorSpec& spec, const std::string& field) {
  const auto code = static_cast<uint8_t>(t.dtype);
  if (!IsKnownDType(code)) {
    return {ErrorCode::kInvalidArgument, field + ".dtype: unknown dtype code " + std::to_string(code)};
  }
  bool allowed = false;
  for (DType d : spec.dtypes) allowed |= d == t.dtype;
  if (!allowed) return {ErrorCode::kInvalidArgument, field + ".dtype: " + DTypeName(t.dtype) + " not accepted"};
  if (t.shape.size() != spec.dims.size()) {
    return {ErrorCode::kInvalidArgument, field + ".shape: expected rank " + std::to_string(spec.dims.size()) + " " +
                                             DimsString(spec.dims) + ", got " + t.ShapeString()};
  }
  for (size_t i = 0; i < spec.dims.size(); ++i) {
    const std::string where = field + ".shape[" + std::to_string(i) + "]";
    if (spec.dims[i] != TensorSpec::kAnyDim && t.shape[i] != spec.dims[i]) {
      return {ErrorCode::kInvalidArgument,
              where + ": expected " + std::to_string(spec.dims[i]) + ", got " + std::to_string(t.shape[i])};
    }
    if (spec.dims[i] == TensorSpec::kAnyDim && t.shape[i] > spec.max_dim) {
      return {ErrorCode::kOutOfRange,
              where + ": " + std::to_string(t.shape[i]) + " exceeds the bound " + std::to_string(spec.max_dim)};
    }
  }
  if (t.data.size() > spec.max_bytes) {
    return {ErrorCode::kOutOfRange, field + ".data: " + std::to_string(t.data.size()) + " bytes exceeds the bound " +
                                        std::to_string(spec.max_bytes)};
  }
  if (!t.ConsistentSize()) {
    return {ErrorCode::kInvalidArgument, field + ".data: shape " + t.ShapeString() + " x " + DTypeName(t.dtype) +
                                             " needs " + std::to_string(t.NumElements() * ItemSize(t.dtype)) +
                                             " bytes, payload has " + std::to_string(t.data.size())};
  }
  if (spec.require_finite && IsFloat(t.dtype)) {
    size_t bad = 0;
    if (!AllFinite(t, &bad)) {
      return {ErrorCode::kNonFinite, field + ".data: non-finite value at flat index " + std::to_string(bad)};
    }
  }
  return Status::Ok();
}

Status ValidateText(const std::string& s, size_t max_bytes, const std::string& field) {
  if (s.size() > max_bytes) {
    return {ErrorCode::kOutOfRange,
            field + ": " + std::to_string(s.size()) + " bytes exceeds the bound " + std::to_string(max_bytes)};
  }
  const auto* p = reinterpret_cast<const unsigned char*>(s.data());
  const size_t n = s.size();
  for (size_t i = 0; i < n;) {
    unsigned char c = p[i];
    if (c < 0x80) {
      if ((c < 0x20 && c != '\t' && c != '\n') || c == 0x7f) {
        return {ErrorCode::kInvalidArgument, field + ": control byte 0x" + std::to_string(c) + " at offset " +
                                                 std::to_string(i)};
      }
      ++i;
      continue;
    }
    int len = (c >> 5) == 0x6 ? 2 : (c >> 4) == 0xe ? 3 : (c >> 3) == 0x1e ? 4 : 0;
    uint32_t cp = len == 2 ? (c & 0x1f) : len == 3 ? (c & 0x0f) : (c & 0x07);
    bool ok = len != 0 && i + len <= n;
    for (int k = 1; ok && k < len; ++k) {
      ok = (p[i + k] & 0xc0) == 0x80;
      cp = (cp << 6) | (p[i + k] & 0x3f);
    }
    // Reject overlong encodings, surrogates and code points past U+10FFFF.
    if (ok) {
      ok = !(len == 2 && cp < 0x80) && !(len == 3 && cp < 0x800) && !(len == 4 && cp < 0x10000) &&
           !(cp >= 0xd800 && cp <= 0xdfff) && cp <= 0x10ffff;
    }
    if (!ok) return {ErrorCode::kInvalidArgument, field + ": invalid UTF-8 at offset " + std::to_string(i)};
    i += len;
  }
  return Status::Ok();
}

Status ValidateEpisodeStep(int64_t episode_id, int32_t step) {
  if (episode_id <= 0) {
    return {ErrorCode::kInvalidArgument, "episode_id: must be > 0, got " + std::to_string(episode_id)};
  }
  if (step < 0) return {ErrorCode::kInvalidArgument, "step: must be >= 0, got " + std::to_string(step)};
  return Status::Ok();
}

Status ValidateObservation(const msg::Observation& o, const ObservationLimits& limits) {
  LAMEM_RETURN_IF_ERROR(ValidateEpisodeStep(o.episode_id, o.step));
  LAMEM_RETURN_IF_ERROR(ValidateText(o.instruction, limits.max_instruction_bytes, "instruction"));
  if (o.instruction.empty()) return {ErrorCode::kInvalidArgument, "instruction: empty"};
  if (o.state.size() > limits.max_state_values) {
    return {ErrorCode::kOutOfRange, "observation.state: " + std::to_string(o.state.size()) +
                                        " values exceeds the bound " + std::to_string(limits.max_state_values)};
  }
  for (size_t i = 0; i < o.state.size(); ++i) {
    if (!std::isfinite(o.state[i])) {
      return {ErrorCode::kNonFinite, "observation.state[" + std::to_string(i) + "]: not finite"};
    }
  }
  if (o.image.size() > limits.max_image_bytes) {
    return {ErrorCode::kOutOfRange, "image: " + std::to_string(o.image.size()) + " bytes exceeds the bound " +
                                        std::to_string(limits.max_image_bytes)};
  }
  // One limit for every format: a PNG/JPEG's dims come from its header, before anything decodes it.
  auto check_dims = [&](uint32_t w, uint32_t h, const char* what) -> Status {
    if (w == 0 || h == 0 || w > limits.max_width || h > limits.max_height) {
      return {ErrorCode::kOutOfRange, std::string(what) + ": " + std::to_string(w) + "x" + std::to_string(h) +
                                          " outside 1.." + std::to_string(limits.max_width) + "x" +
                                          std::to_string(limits.max_height)};
    }
    return Status::Ok();
  };
  switch (static_cast<msg::ImageFormat>(o.image_format)) {
    case msg::ImageFormat::kRawRgb8: {
      LAMEM_RETURN_IF_ERROR(check_dims(o.width, o.height, "width/height"));
      const size_t need = size_t{o.width} * o.height * 3;
      if (o.image.size() != need) {
        return {ErrorCode::kInvalidArgument, "image: raw RGB8 " + std::to_string(o.width) + "x" +
                                                 std::to_string(o.height) + " needs " + std::to_string(need) +
                                                 " bytes, got " + std::to_string(o.image.size())};
      }
      return Status::Ok();
    }
    case msg::ImageFormat::kPng:
    case msg::ImageFormat::kJpeg: {
      if (o.image.empty()) return {ErrorCode::kInvalidArgument, "image: empty encoded image"};
      const bool png = o.image_format == static_cast<uint8_t>(msg::ImageFormat::kPng);
      uint32_t w = 0, h = 0;
      LAMEM_RETURN_IF_ERROR(ReadImageHeader(png ? ImageContainer::kPng : ImageContainer::kJpeg, o.image.data(),
                                            o.image.size(), &w, &h));
      return check_dims(w, h, png ? "image: PNG header's width/height" : "image: JPEG header's width/height");
    }
  }
  return {ErrorCode::kInvalidArgument, "image_format: unknown code " + std::to_string(o.image_format)};
}

}  // namespace lamem

namespace lamem {

Status ValidateEpisodeControl(const msg::EpisodeControl& c, size_t max_text_bytes) {
  LAMEM_RETURN_IF_ERROR(ValidateEpisodeStep(c.episode_id, 0));
  if (c.command > static_cast<uint8_t>(msg::EpisodeCommand::kEnd)) {
    return {ErrorCode::kInvalidArgument, "command: unknown code " + std::to_string(c.command)};
  }
  LAMEM_RETURN_IF_ERROR(ValidateText(c.instruction, max_text_bytes, "episode_control.instruction"));
  return ValidateText(c.task, max_text_bytes, "episode_control.task");
}

}  // namespace lamem

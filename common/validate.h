// Validation at the edge: every message a service receives is checked here
// before any model code sees it. Each check returns a Status whose message
// names the offending field (e.g. "visual_tokens.shape[1]: expected 256, got 255"),
// which the service logs and publishes as a ServiceError.
//
// Stateless and thread-safe.
#pragma once

#include <cstdint>
#include <optional>
#include <string>
#include <vector>

#include "common/messages.h"
#include "common/status.h"
#include "common/tensor.h"

namespace lamem {

// What a tensor field must look like. A fixed dim must match exactly; a dim of
// kAnyDim accepts any size up to max_dim; max_bytes bounds the payload
// whatever the shape says.
struct TensorSpec {
  static constexpr int64_t kAnyDim = -1;
  std::vector<int64_t> dims;              // expected rank and sizes
  std::vector<DType> dtypes = {DType::kF32, DType::kF16, DType::kBF16};
  uint32_t max_dim = 1u << 20;
  size_t max_bytes = size_t{64} << 20;
  bool require_finite = true;
};

// Checks dtype known and allowed, rank, each dim, shape product == payload
// length, size bounds and (for float dtypes) finiteness.
Status ValidateTensor(const Tensor& t, const TensorSpec& spec, const std::string& field);

// True when every element of a float32/float16/bfloat16 tensor is finite.
// On failure `first_bad` (if given) receives the flat index of the first bad element.
bool AllFinite(const Tensor& t, size_t* first_bad = nullptr);

struct ObservationLimits {
  uint32_t max_width = 4096;
  uint32_t max_height = 4096;
  size_t max_image_bytes = size_t{64} << 20;
  size_t max_instruction_bytes = 1024;
  // Proprioceptive values (Observation.state); whether their count matches
  // the checkpoint is the encoder's check (services/encoder/state_projector.h).
  size_t max_state_values = 64;
};

// Episode id > 0, step >= 0, known image format, raw RGB8 size = w*h*3,
// a PNG/JPEG's header dims (image_header.h) within the same max_width x
// max_height as a raw image's, instruction valid UTF-8 without control bytes
// (other than none) and within bounds, state at most max_state_values finite
// values.
Status ValidateObservation(const msg::Observation& o, const ObservationLimits& limits = {});

// EpisodeControl: episode id > 0, a known command, instruction and task
// checked like an Observation's instruction (valid UTF-8, no control bytes,
// at most max_text_bytes; empty allowed, as an end carries none).
Status ValidateEpisodeControl(const msg::EpisodeControl& c, size_t max_text_bytes = 1024);

// Valid UTF-8, no NUL or C0 control characters except '\t' and '\n'.
Status ValidateText(const std::string& s, size_t max_bytes, const std::string& field);

// episode_id > 0 and step >= 0: every per-step message needs these.
Status ValidateEpisodeStep(int64_t episode_id, int32_t step);

}  // namespace lamem

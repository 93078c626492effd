// The engine's error helpers over the project-wide lamem::Status
// (common/status.h): functions that can fail on bad input (config, weights,
// tokenizer, forward passes) return a Status naming what was wrong; callers
// at the service edge log it and answer with msg::ServiceError.
#pragma once

#include <string>
#include <utility>

#include "common/status.h"

namespace lamem::nn {

using lamem::Status;

inline Status InvalidArgumentError(std::string m) { return Status(ErrorCode::kInvalidArgument, std::move(m)); }
inline Status OutOfRangeError(std::string m) { return Status(ErrorCode::kOutOfRange, std::move(m)); }
inline Status NotFoundError(std::string m) { return Status(ErrorCode::kNotFound, std::move(m)); }
inline Status CorruptDataError(std::string m) { return Status(ErrorCode::kCorruptData, std::move(m)); }
inline Status InternalError(std::string m) { return Status(ErrorCode::kInternal, std::move(m)); }
// Prefixes context to a failed status ("loading llm.layers.3: ...").
inline Status WithContext(const Status& s, const std::string& context) {
  return s.ok() ? s : Status(s.code(), context + ": " + s.message());
}

}  // namespace lamem::nn

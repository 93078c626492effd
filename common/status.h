// Error codes and Status: how lamem reports bad input without exceptions
// crossing a service boundary. A Status is cheap to copy; ok() when code is kOk.
// The codes travel in msg::ServiceError::code; docs/ARCHITECTURE.md lists them.
#pragma once

#include <cstdint>
#include <string>
#include <utility>

namespace lamem {

enum class ErrorCode : int32_t {
  kOk = 0,
  kInvalidArgument = 1,   // malformed message: bad shape, dtype, size, field value
  kNonFinite = 2,         // NaN or Inf where finite values are required
  kOutOfRange = 3,        // a dim or length beyond the configured bounds
  kUnknownEpisode = 4,    // episode never started, or already ended
  kOutOfOrder = 5,        // a step arrived before its predecessor was served
  kDuplicate = 6,         // a step already served (answered from cache where possible)
  kDeadlineExceeded = 7,  // an input this stage needs did not arrive in time
  kCorruptData = 8,       // corrupt weights, store or vault file
  kNotFound = 9,          // missing file, tensor or config entry
  kInternal = 10,         // a bug: an invariant of lamem itself failed
  kUnavailable = 11,      // a dependency (peer stage, store) is not ready
  kDataLost = 12,         // the store is behind what it committed and acknowledged (rolled back)
  kResourceExhausted = 13,  // a configured cap (open episodes, queue) is reached
};

const char* ErrorCodeName(ErrorCode code);

class Status {
 public:
  Status() = default;
  Status(ErrorCode code, std::string message) : code_(code), message_(std::move(message)) {}
  static Status Ok() { return {}; }

  bool ok() const { return code_ == ErrorCode::kOk; }
  ErrorCode code() const { return code_; }
  const std::string& message() const { return message_; }
  std::string ToString() const;  // "INVALID_ARGUMENT: ..."

 private:
  ErrorCode code_ = ErrorCode::kOk;
  std::string message_;
};

#ifndef LAMEM_RETURN_IF_ERROR
#define LAMEM_RETURN_IF_ERROR(expr)   \
  do {                                \
    auto _lamem_st = (expr);          \
    if (!_lamem_st.ok()) return _lamem_st; \
  } while (0)
#endif

}  // namespace lamem

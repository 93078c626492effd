// lamem::nn::Status: the error type of the model engine (config, weights,
// tokenizer, forward passes). Functions that can fail on bad input return a
// Status (or take one by pointer) instead of throwing or crashing; callers at
// the service edge log message() and answer the request with an error.
// A Status is a value type; thread-compatible.
#pragma once

#include <string>
#include <utility>

namespace lamem::nn {

class Status {
 public:
  enum class Code { kOk = 0, kInvalidArgument, kNotFound, kDataLoss, kIo, kInternal };

  Status() = default;  // OK
  static Status Ok() { return Status(); }
  static Status InvalidArgument(std::string m) { return Status(Code::kInvalidArgument, std::move(m)); }
  static Status NotFound(std::string m) { return Status(Code::kNotFound, std::move(m)); }
  static Status DataLoss(std::string m) { return Status(Code::kDataLoss, std::move(m)); }
  static Status Io(std::string m) { return Status(Code::kIo, std::move(m)); }
  static Status Internal(std::string m) { return Status(Code::kInternal, std::move(m)); }

  bool ok() const { return code_ == Code::kOk; }
  Code code() const { return code_; }
  const std::string& message() const { return message_; }
  // "InvalidArgument: <message>" (or "OK").
  std::string ToString() const;
  // Prefixes context, e.g. s.With("loading llm.layers.3").
  Status With(const std::string& context) const {
    return ok() ? *this : Status(code_, context + ": " + message_);
  }

 private:
  Status(Code c, std::string m) : code_(c), message_(std::move(m)) {}
  Code code_ = Code::kOk;
  std::string message_;
};

}  // namespace lamem::nn

#define LAMEM_RETURN_IF_ERROR(expr)               \
  do {                                            \
    ::lamem::nn::Status _lamem_st = (expr);       \
    if (!_lamem_st.ok()) return _lamem_st;        \
  } while (0)

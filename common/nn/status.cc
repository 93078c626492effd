#include "common/nn/status.h"

namespace lamem::nn {

std::string Status::ToString() const {
  switch (code_) {
    case Code::kOk: return "OK";
    case Code::kInvalidArgument: return "InvalidArgument: " + message_;
    case Code::kNotFound: return "NotFound: " + message_;
    case Code::kDataLoss: return "DataLoss: " + message_;
    case Code::kIo: return "Io: " + message_;
    case Code::kInternal: return "Internal: " + message_;
  }
  return "Unknown: " + message_;
}

}  // namespace lamem::nn

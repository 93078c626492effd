#include "common/model/memory_conditioning.h"

#include "common/validate.h"

namespace lamem {

namespace {
Status ValidateRows(const ModelConfig& c, const Tensor& t, bool long_term, ConditioningRows rows,
                    const std::string& field) {
  const bool off = long_term ? !c.memory.use_long : !c.memory.use_short;
  if (rows.max == 0) {
    if (t.data.empty() && (t.shape.empty() || t.NumElements() == 0)) return Status::Ok();
    return {ErrorCode::kInvalidArgument,
            field + ": must be empty (memory.consumer " + MemoryConsumerName(c.memory.consumer) +
                (off ? ", vault switched off" : "") + "), got " + t.ShapeString()};
  }
  TensorSpec spec;
  spec.dims = {rows.min == rows.max ? rows.max : TensorSpec::kAnyDim, c.llm.hidden};
  spec.max_dim = static_cast<uint32_t>(rows.max);
  LAMEM_RETURN_IF_ERROR(ValidateTensor(t, spec, field));
  const int n = static_cast<int>(t.shape[0]);
  if (!rows.Accepts(n))
    return {ErrorCode::kInvalidArgument, field + ".shape[0]: " + MemoryConsumerName(c.memory.consumer) +
                                             " needs a multiple of " + std::to_string(rows.unit) + " rows up to " +
                                             std::to_string(rows.max) + ", got " + std::to_string(n)};
  return Status::Ok();
}
}  // namespace

Status ValidateMemoryConditioning(const ModelConfig& c, const Tensor& t, bool long_term, const std::string& field) {
  return ValidateRows(c, t, long_term, long_term ? c.PolicyMemoryLongRows() : c.PolicyMemoryShortRows(), field);
}

Status ValidateMemoryTokens(const ModelConfig& c, const Tensor& t, bool long_term, const std::string& field) {
  return ValidateRows(c, t, long_term, long_term ? c.MemoryLongRows() : c.MemoryShortRows(), field);
}

}  // namespace lamem

#include "common/memory_conditioning.h"

#include "common/validate.h"

namespace lamem {

Status ValidateMemoryConditioning(const ModelConfig& c, const Tensor& t, bool long_term, const std::string& field) {
  const ConditioningRows rows = long_term ? c.PolicyMemoryLongRows() : c.PolicyMemoryShortRows();
  if (rows.max == 0) {
    if (t.data.empty() && (t.shape.empty() || t.NumElements() == 0)) return Status::Ok();
    return {ErrorCode::kInvalidArgument,
            field + ": must be empty (memory.consumer " + MemoryConsumerName(c.memory.consumer) +
                (c.MemoryToActionExpert() ? ", vault switched off" : "") + "), got " + t.ShapeString()};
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

}  // namespace lamem

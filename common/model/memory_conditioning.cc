#include "common/model/memory_conditioning.h"

#include "common/validate.h"

namespace lamem {

namespace {
Status ValidateRows(const MemoryConsumption& m, int hidden, const Tensor& t, bool long_term, ConditioningRows rows,
                    const std::string& field) {
  if (rows.max == 0) {
    if (t.data.empty() && (t.shape.empty() || t.NumElements() == 0)) return Status::Ok();
    return {ErrorCode::kInvalidArgument, field + ": must be empty (memory.consumer " + m.name() +
                                             (m.VaultOn(long_term) ? "" : ", vault switched off") + "), got " +
                                             t.ShapeString()};
  }
  TensorSpec spec;
  spec.dims = {rows.min == rows.max ? rows.max : TensorSpec::kAnyDim, hidden};
  spec.max_dim = static_cast<uint32_t>(rows.max);
  LAMEM_RETURN_IF_ERROR(ValidateTensor(t, spec, field));
  const int n = static_cast<int>(t.shape[0]);
  if (!rows.Accepts(n))
    return {ErrorCode::kInvalidArgument, field + ".shape[0]: " + m.name() + " needs a multiple of " +
                                             std::to_string(rows.unit) + " rows up to " + std::to_string(rows.max) +
                                             ", got " + std::to_string(n)};
  return Status::Ok();
}
}  // namespace

Status ValidateMemoryConditioning(const MemoryConsumption& m, int hidden, const Tensor& t, bool long_term,
                                  const std::string& field) {
  return ValidateRows(m, hidden, t, long_term, m.PolicyRows(long_term), field);
}

Status ValidateMemoryTokens(const MemoryConsumption& m, int hidden, const Tensor& t, bool long_term,
                            const std::string& field) {
  return ValidateRows(m, hidden, t, long_term, m.ReadRows(long_term), field);
}

Status ValidateMemoryConditioning(const ModelConfig& c, const Tensor& t, bool long_term, const std::string& field) {
  return ValidateMemoryConditioning(*MemoryConsumption::Create(c), c.llm.hidden, t, long_term, field);
}

Status ValidateMemoryTokens(const ModelConfig& c, const Tensor& t, bool long_term, const std::string& field) {
  return ValidateMemoryTokens(*MemoryConsumption::Create(c), c.llm.hidden, t, long_term, field);
}

}  // namespace lamem

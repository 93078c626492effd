// What the memory tensors must look like, per the checkpoint's memory
// consumption (MemoryConsumption::ReadRows / PolicyRows, memory_consumption.h;
// docs/MODEL.md). As the memory service sends them (MemoryTokens.memory_short /
// memory_long):
//   weaver, policy_side      M_short exactly [L_s x C], M_long exactly [L_l x C] (eq. 8)
//   raw_retrieval, weaver_raw  Z_v [k N_s x C], Z_c [k N_a x C], 0 <= k <= K
//                            (eq. 7; k grows while a vault fills up)
// As the action expert receives them (ActionTokens.memory_short / memory_long):
// the same for policy_side and raw_retrieval, no rows (both tensors empty)
// when the memory is woven into S_t (weaver, weaver_raw).
// A vault switched off (use_short / use_long false) has no rows.
// Stateless and thread-safe.
#pragma once

#include <string>

#include "common/model/config.h"
#include "common/model/memory_consumption.h"
#include "common/status.h"
#include "common/tensor.h"

namespace lamem {

// Checks one tensor: dtype, rank 2, C columns, rows as above, payload size,
// finite values. `field` names it in the error ("memory_short.shape[0]: ...").
// Under the weaver (or with the vault off) an empty tensor of any shape,
// including a default-constructed one, is accepted.
Status ValidateMemoryConditioning(const ModelConfig& c, const Tensor& t, bool long_term, const std::string& field);
// The same for MemoryTokens (the memory service's rows: ReadRows).
Status ValidateMemoryTokens(const ModelConfig& c, const Tensor& t, bool long_term, const std::string& field);
// The same two for a MemoryConsumption created once (the stages); `hidden` is C.
Status ValidateMemoryConditioning(const MemoryConsumption& m, int hidden, const Tensor& t, bool long_term,
                                  const std::string& field);
Status ValidateMemoryTokens(const MemoryConsumption& m, int hidden, const Tensor& t, bool long_term,
                            const std::string& field);

}  // namespace lamem

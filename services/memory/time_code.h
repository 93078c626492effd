// Time code: when a retrieved unit was written, added to its value as the
// condenser (or raw_retrieval / weaver_raw) reads it. Off unless memory.time_code > 0.
//
//   code_j      = s * sin(m f_j),  code_{C/2+j} = s * cos(m f_j),  j < C/2
//   m           = (first_step + last_step) / 2   (a merged unit's midpoint)
//   f_j         = 1000^(-j / (C/2))
//
// computed in double and rounded to float, as training/lamem_ref/memory.py's
// time_code() does. Why: a reader of several retrieved units otherwise cannot
// tell a task's intro from the steps after it (measured on the cue and
// hidden intros). Keys, retrieval and merges are unaffected.
// Pure functions: thread-safe.
#pragma once

#include <cstdint>

namespace lamem::memory {

// out[0, dim) = the code of a unit covering first..last, scale s. dim even.
void TimeCode(int32_t first, int32_t last, float scale, int dim, float* out);

// out = value + code on every one of `rows` rows of `dim` floats (out may
// alias value).
void AddTimeCode(int32_t first, int32_t last, float scale, int dim, int rows, const float* value, float* out);

}  // namespace lamem::memory

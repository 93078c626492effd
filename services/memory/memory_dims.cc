#include "services/memory/memory_dims.h"

#include <string>

#include "common/model/memory_consumption.h"

namespace lamem::memory {

namespace {

bool IsSquare(int n, int* root) {
  int r = 0;
  while ((r + 1) * (r + 1) <= n) ++r;
  *root = r;
  return r * r == n;
}

Status Bad(const std::string& m) { return Status(ErrorCode::kInvalidArgument, "memory config: " + m); }

}  // namespace

nn::BlockOptions MemoryBlockOptions(const MemoryDims& d) {
  nn::BlockOptions o;
  o.dim = d.hidden;
  o.heads = d.m.heads;
  o.mlp_hidden = d.mlp_hidden();
  o.qkv_bias = true;
  o.norm_affine = true;
  o.norm_eps = d.ln_eps;
  o.act = nn::Activation::kGeluErf;
  o.layerscale = false;
  return o;
}

Status MemoryDims::FromConfig(const ModelConfig& c, MemoryDims* out) {
  MemoryDims d;
  d.hidden = c.llm.hidden;
  d.n_image_tokens = c.NumPatches();
  d.n_action_tokens = c.llm.n_action_queries;
  d.max_instruction_tokens = c.llm.max_instruction_tokens;
  d.m = c.memory;
  LAMEM_RETURN_IF_ERROR(d.Validate());
  *out = d;
  return Status::Ok();
}

Status MemoryDims::Validate() const {
  if (!any()) return Status::Ok();  // memory off: nothing is computed
  const bool condenses = MemoryConsumption::Create(m, n_action_tokens)->Condenses();  // L_s, L_l matter (eq. 8)
  if (hidden < 4 || hidden % 4) return Bad("llm.hidden must be a positive multiple of 4 (SE width C/4)");
  if (m.heads <= 0 || hidden % m.heads) return Bad("memory.heads must divide llm.hidden");
  if (m.blocks < 0) return Bad("memory.blocks must be >= 0");
  if (mlp_hidden() < 1) return Bad("memory.mlp_ratio * llm.hidden must be >= 1");
  if (m.n_query_slots < 1) return Bad("memory.n_query_slots must be >= 1");
  if (m.capacity < 1) return Bad("memory.capacity must be >= 1");
  if (m.top_k < 1) return Bad("memory.top_k must be >= 1");
  if (max_instruction_tokens < 0) return Bad("llm.max_instruction_tokens must be >= 0");
  if (m.use_short) {
    int gi = 0, gs = 0;
    if (n_image_tokens < 1 || !IsSquare(n_image_tokens, &gi))
      return Bad("the image token count N_i=" + std::to_string(n_image_tokens) + " must be a square grid");
    if (m.n_short_tokens < 1 || !IsSquare(m.n_short_tokens, &gs))
      return Bad("memory.n_short_tokens=" + std::to_string(m.n_short_tokens) + " must be a perfect square");
    if (gs > gi)
      return Bad("memory.n_short_tokens grid (" + std::to_string(gs) + ") exceeds the patch grid (" +
                 std::to_string(gi) + ")");
    if (m.n_short_latents < 1 && condenses) return Bad("memory.n_short_latents must be >= 1");
  }
  if (m.use_long) {
    if (n_action_tokens < 1) return Bad("llm.n_action_queries must be >= 1 for the long-term vault");
    if (m.n_long_latents < 1 && condenses) return Bad("memory.n_long_latents must be >= 1");
  }
  return Status::Ok();
}

long long MemoryParameterCount(const MemoryDims& d) {
  if (!d.any()) return 0;
  const long long C = d.hidden, R = d.reduce_width(), S = d.se_hidden();
  const long long per_stack = d.m.blocks * nn::BlockParameterCount(MemoryBlockOptions(d)) + 2 * C;  // + final LN
  long long n = per_stack + d.m.n_query_slots * C;                                   // seeker
  if (d.m.use_short) n += (C * R + R) + (R * S + S) + (S * R + R) + (R * C + C);     // curator
  const bool condenses = MemoryConsumption::Create(d.m, d.n_action_tokens)->Condenses();
  if (d.m.use_short && condenses) n += per_stack + d.m.n_short_latents * C + C * C + C;  // condenser.short
  if (d.m.use_long && condenses) n += per_stack + d.m.n_long_latents * C + C * C + C;    // condenser.long
  return n;
}

}  // namespace lamem::memory

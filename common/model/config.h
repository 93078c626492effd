// lamem::ModelConfig: the model's sizes, read from a checkpoint's
// config.json (or configs/<name>.json). One schema for every module; the
// memory modules read `memory`. See docs/MODEL.md for each field's meaning.
//
// {"name", "note"?, "image_size",
//  "vision": [{patch, width, depth, heads, mlp, class_token, registers, layerscale, mean[3], std[3]}],
//  "llm": {vocab, hidden, layers, heads, ffn, rope_theta, rms_eps, n_action_queries, max_instruction_tokens},
//  "memory": {n_short_tokens, capacity, top_k, n_query_slots, n_short_latents, n_long_latents,
//             heads, mlp_ratio, blocks, use_short, use_long, consumer?, time_code?, curator_residual?, gate?},
//   (consumer: weaver | policy_side | raw_retrieval | weaver_raw)
//  "action_expert": {hidden, depth, heads, horizon, action_dim, train_steps, inference_steps, cfg_scale},
//  "state"?: {names: [S strings], units: [S strings]},
//  "action_space"?: {representation: "delta" | "absolute", names: [action_dim strings], units: [...]}}
// Plain values: thread-compatible.
#pragma once

#include <array>
#include <string>
#include <vector>

#include "common/nn/status.h"

namespace lamem {

struct VisionConfig {
  int patch = 14;
  int width = 0;
  int depth = 0;
  int heads = 0;
  int mlp = 0;
  bool class_token = true;
  int registers = 0;
  bool layerscale = false;
  std::array<float, 3> mean{{0.5f, 0.5f, 0.5f}};
  std::array<float, 3> std{{0.5f, 0.5f, 0.5f}};
};

struct LlmConfig {
  int vocab = 0;
  int hidden = 0;  // C
  int layers = 0;
  int heads = 0;
  int ffn = 0;
  float rope_theta = 10000.f;
  float rms_eps = 1e-5f;
  int n_action_queries = 0;  // N_a
  int max_instruction_tokens = 0;
};

// Who consumes the memory read (docs/MODEL.md; each one MemoryConsumption, memory_consumption.h):
//   kWeaver       M_short / M_long woven into the VLM sequence S_t (eq. 9; the paper's model)
//   kPolicySide   Table 4 "Policy-side Memory": M_short / M_long go to the action expert as
//                 extra DiT conditioning tokens; S_t holds no memory tokens
//   kRawRetrieval Table 4 "Raw Retrieval Conditioning": no condenser; the retrieved vault
//                 values Z_v / Z_c (eq. 7) go to the action expert as extra DiT tokens
//   kWeaverRaw    no condenser; Z_v / Z_c themselves are woven into S_t in place of
//                 M_short / M_long (eq. 9 with eq. 8 left out; docs/MODEL.md says why)
// JSON "memory.consumer": "weaver" (default when absent), "policy_side", "raw_retrieval",
// "weaver_raw".
enum class MemoryConsumer { kWeaver, kPolicySide, kRawRetrieval, kWeaverRaw };
const char* MemoryConsumerName(MemoryConsumer c);

// Rows one memory tensor may have: a multiple of `unit` in [min, max]
// (weaver, policy_side: exactly L; raw_retrieval, weaver_raw: k units of N
// rows, 0 <= k <= K; a vault switched off: 0).
struct ConditioningRows {
  int min = 0, max = 0, unit = 1;
  bool Accepts(int rows) const { return rows >= min && rows <= max && (unit <= 0 || rows % unit == 0); }
};

struct MemoryConfig {
  int n_short_tokens = 0;   // N_s: tokens per short-term unit (eq. 3)
  int capacity = 0;         // L: units per vault before a merge (eq. 4)
  int top_k = 0;            // K: units retrieved per vault (eq. 7)
  int n_query_slots = 0;    // K_q (eq. 6)
  int n_short_latents = 0;  // L_s (eq. 8)
  int n_long_latents = 0;   // L_l (eq. 8)
  int heads = 0;
  float mlp_ratio = 4.f;
  int blocks = 2;
  bool use_short = true;
  bool use_long = true;
  MemoryConsumer consumer = MemoryConsumer::kWeaver;
  // s of the time code added to every retrieved unit as it is read
  // (services/memory/time_code.h); 0 = off, the default when absent.
  float time_code = 0.f;
  // C_s with a skip path, v_s = P + SE(P) (services/memory/curator.h); false
  // (the default when absent): v_s = SE(P).
  bool curator_residual = false;
  // JSON "gate": "tanh" puts the woven memory into the LLM through a
  // zero-initialised tanh gate per layer and head (services/reasoner/llama.h,
  // docs/MODEL.md "Memory gate") instead of as rows of S_t; "none" (the
  // default when absent): rows of S_t, eq. 9 as written.
  bool gated = false;
};

struct ActionExpertConfig {
  int hidden = 0;
  int depth = 0;
  int heads = 0;
  int horizon = 16;   // H
  int action_dim = 7;
  int train_steps = 100;
  int inference_steps = 10;
  float cfg_scale = 1.f;  // 1 = no classifier-free guidance
};

// The proprioceptive vector q the checkpoint reads (docs/MODEL.md "State
// token"): S = names.size() values in the order and units named; S = 0
// (section absent or empty) means no state token. S <= kMaxStateDim.
struct StateConfig {
  static constexpr int kMaxStateDim = 32;
  std::vector<std::string> names;
  std::vector<std::string> units;
  int dim() const { return static_cast<int>(names.size()); }
};

// What an action row means (docs/MODEL.md "Action space"):
//   kDelta    [dx, dy, dz, droll, dpitch, dyaw, gripper]: end-effector deltas (m, rad)
//   kAbsolute [x, y, z, roll, pitch, yaw, gripper]: end-effector targets in the
//             robot's base frame (m, rad); the robot converts them to deltas
//             against its current state as it executes them
// gripper > 0.5 = open in both. JSON "action_space.representation": "delta"
// (default when absent) or "absolute".
enum class ActionRepresentation { kDelta, kAbsolute };
const char* ActionRepresentationName(ActionRepresentation r);

struct ActionSpaceConfig {
  ActionRepresentation representation = ActionRepresentation::kDelta;
  // One per action dimension (action_expert.action_dim of them).
  std::vector<std::string> names{"dx", "dy", "dz", "droll", "dpitch", "dyaw", "gripper"};
  std::vector<std::string> units{"m", "m", "m", "rad", "rad", "rad", "open"};
  bool IsDefault() const;
};

struct ModelConfig {
  std::string name;
  std::string note;
  // The note as one start-up line: its first line and first sentence,
  // without parenthesised pointers into training/ (how a checkpoint was made
  // is docs/TRAINING.md's business, not a log line's).
  std::string Summary() const;
  int image_size = 224;
  std::vector<VisionConfig> vision;
  LlmConfig llm;
  MemoryConfig memory;
  ActionExpertConfig action_expert;
  StateConfig state;
  ActionSpaceConfig action_space;

  int GridSize() const { return vision.empty() ? 0 : image_size / vision[0].patch; }
  int NumPatches() const { return GridSize() * GridSize(); }  // N_i
  int VisionFeatureDim() const;                               // F = sum of widths
  // Shorthands of MemoryConsumption::Create(*this). Most memory tokens the
  // weaver places after BOS (0 for a vault switched off, and 0 when the
  // memory goes to the action expert); weaver_raw: up to K (N_s + N_a).
  int NumMemoryTokens() const;
  // The memory is woven into S_t (weaver or weaver_raw).
  bool WeavesMemory() const;
  // The memory service hands the retrieved units themselves, no condenser
  // (raw_retrieval or weaver_raw).
  bool RawMemory() const;
  // Rows of MemoryTokens.memory_short / memory_long as the memory service
  // sends them, for every consumer.
  ConditioningRows MemoryShortRows() const;
  ConditioningRows MemoryLongRows() const;
  // The memory is not woven and a vault is on: the action expert takes extra
  // conditioning tokens (training/lamem_ref/ablations.py).
  bool MemoryToActionExpert() const;
  // Rows of ActionTokens.memory_short / memory_long (both max 0 when the
  // memory is woven).
  ConditioningRows PolicyMemoryShortRows() const;
  ConditioningRows PolicyMemoryLongRows() const;
  // Learned slot positions policy_memory.pos (ablations.n_slots): short
  // rows use slots [0, short max), long rows start at the short max.
  int PolicyMemorySlots() const { return PolicyMemoryShortRows().max + PolicyMemoryLongRows().max; }
  // S, and the state tokens s_t in S_t: 1 when the checkpoint reads a state, else 0.
  int StateDim() const { return state.dim(); }
  int NumStateTokens() const { return state.dim() > 0 ? 1 : 0; }
  // Length of S_t for a prompt of n_prompt tokens (BOS included), eq. 9
  // with the state token.
  int SequenceLength(int n_prompt) const;
};

// Parses and validates (positive sizes, divisible heads, a common patch
// grid, ...). Errors name the offending field.
nn::Status ParseConfig(const std::string& json_text, ModelConfig* out);
nn::Status LoadConfig(const std::string& path, ModelConfig* out);
nn::Status ValidateConfig(const ModelConfig& c);
std::string ConfigToJson(const ModelConfig& c);

// Parameter counts from the config alone (nothing allocated).
struct ParameterBreakdown {
  long long vision = 0;         // all backbones, every block (the last one is unused at inference)
  long long projector = 0;
  long long llm = 0;            // embed_tokens + layers + norm (no lm_head: unused)
  long long weaver = 0;         // b_s, b_l, action queries
  long long memory = 0;         // curator/seeker/condenser (see config.cc for the assumed layout)
  long long action_expert = 0;
  long long policy_memory = 0;  // policy_memory.embed + .pos (memory.consumer != weaver)
  long long state_projector = 0;  // state_projector.weight + .bias (S > 0)
  long long total = 0;
};
ParameterBreakdown ParameterCount(const ModelConfig& c);

}  // namespace lamem

// The plain C++ messages lamem's services exchange. They mirror
// idl/lamem.idl field for field; common/transport converts them to and from
// each vendor's generated types, so no DDS type ever reaches service or model
// code. Value types; not thread-safe.
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include "common/tensor.h"

namespace lamem::msg {

enum class ImageFormat : uint8_t { kRawRgb8 = 0, kPng = 1, kJpeg = 2 };

struct Observation {
  int64_t episode_id = 0;
  int32_t step = 0;
  int64_t stamp_ns = 0;
  int64_t seed = 0;
  std::string instruction;
  uint8_t image_format = 0;  // ImageFormat; kept raw so receivers can reject unknown codes
  uint32_t width = 0;
  uint32_t height = 0;
  std::vector<uint8_t> image;
  // The proprioceptive vector the robot reports (services/robot/environment.h
  // Environment::State), in the units the checkpoint's config.json "state"
  // section declares. A checkpoint without a state section ignores it.
  std::vector<float> state;
};

struct EncodedObservation {
  int64_t episode_id = 0;
  int32_t step = 0;
  int64_t stamp_ns = 0;
  int64_t seed = 0;
  Tensor visual_tokens;       // X_t [N_i x C]
  Tensor instruction_tokens;  // I   [N_I x C]
  Tensor state_tokens;        // s_t [1 x C] f32 when the checkpoint reads a state, else [0 x C]
};

struct RetrievalTrace {
  std::vector<int32_t> short_unit_ids;
  std::vector<float> short_scores;
  std::vector<int32_t> long_unit_ids;
  std::vector<float> long_scores;
  uint32_t short_vault_size = 0;
  uint32_t long_vault_size = 0;
};

struct MemoryTokens {
  int64_t episode_id = 0;
  int32_t step = 0;
  int64_t stamp_ns = 0;
  Tensor memory_short;  // M_short [L_s x C] (raw_retrieval, weaver_raw: Z_v [k N_s x C])
  Tensor memory_long;   // M_long  [L_l x C] (raw_retrieval, weaver_raw: Z_c [k N_a x C])
  RetrievalTrace trace;
};

struct ActionTokens {
  int64_t episode_id = 0;
  int32_t step = 0;
  int64_t stamp_ns = 0;
  int64_t seed = 0;
  Tensor action_tokens;  // Z_action [N_a x C]
  // Memory conditioning of the action expert (MemoryConsumption::PolicyRows,
  // common/model/memory_consumption.h): policy_side M_short [L_s x C] / M_long
  // [L_l x C], raw_retrieval Z_v / Z_c; empty [0 x C] when the memory is woven.
  Tensor memory_short;
  Tensor memory_long;
};

// What ActionChunk.actions rows are (the checkpoint's action_space):
// kDelta end-effector deltas [dx, dy, dz, droll, dpitch, dyaw, gripper],
// kAbsolute end-effector targets [x, y, z, roll, pitch, yaw, gripper] in the
// robot's base frame (m, rad); gripper > 0.5 = open in both.
enum class ActionRepresentation : uint8_t { kDelta = 0, kAbsolute = 1 };
bool IsKnownActionRepresentation(uint8_t code);

struct ActionChunk {
  int64_t episode_id = 0;
  int32_t step = 0;
  int64_t stamp_ns = 0;
  Tensor actions;  // [H x 7]
  uint8_t representation = 0;  // ActionRepresentation; kept raw so receivers can reject unknown codes
};

enum class EpisodeCommand : uint8_t { kStart = 0, kReset = 1, kEnd = 2 };

struct EpisodeControl {
  int64_t episode_id = 0;
  uint8_t command = 0;  // EpisodeCommand
  int64_t stamp_ns = 0;
  int64_t seed = 0;
  std::string instruction;
  std::string task;
};

struct ServiceError {
  int64_t episode_id = 0;
  int32_t step = 0;
  int64_t stamp_ns = 0;
  std::string stage;
  int32_t code = 0;  // ErrorCode (common/status.h)
  std::string message;
};

struct VaultUnitInfo {
  int32_t unit_id = 0;
  int32_t first_step = 0;
  int32_t last_step = 0;
  int32_t merged_count = 0;
  float next_key_cosine = 0.0f;
};

struct VaultState {
  int64_t episode_id = 0;
  int32_t last_step = 0;
  int64_t stamp_ns = 0;
  uint32_t capacity = 0;
  uint32_t short_merges = 0;
  uint32_t long_merges = 0;
  std::vector<VaultUnitInfo> short_units;
  std::vector<VaultUnitInfo> long_units;
  bool open = false;
};

struct Heartbeat {
  int64_t instance_id = 0;
  int64_t stamp_ns = 0;
  std::string service;
  std::string version;
  std::string model_id;
  std::string vendor;
  bool ready = false;
  float load = 0.0f;
  uint64_t handled = 0;
  uint64_t errors = 0;
};

// State transfer between memory replicas (idl/lamem.idl MemorySync).
struct MemorySync {
  int64_t episode_id = 0;  // -1: every open episode (request), the end of a reply to that
  int64_t stamp_ns = 0;
  int64_t requester = 0;
  int32_t shard = 0;
  int32_t num_shards = 1;
  int32_t replica = 0;
  int32_t last_step = -1;
  bool found = false;
  std::vector<uint8_t> snapshot;
};

// Field-wise equality, used by tests and by idempotent-replay checks.
bool operator==(const RetrievalTrace& a, const RetrievalTrace& b);
bool operator==(const VaultUnitInfo& a, const VaultUnitInfo& b);
#define LAMEM_MSG_EQ(T) bool operator==(const T& a, const T& b);
LAMEM_MSG_EQ(Observation)
LAMEM_MSG_EQ(EncodedObservation)
LAMEM_MSG_EQ(MemoryTokens)
LAMEM_MSG_EQ(ActionTokens)
LAMEM_MSG_EQ(ActionChunk)
LAMEM_MSG_EQ(EpisodeControl)
LAMEM_MSG_EQ(ServiceError)
LAMEM_MSG_EQ(VaultState)
LAMEM_MSG_EQ(Heartbeat)
LAMEM_MSG_EQ(MemorySync)
#undef LAMEM_MSG_EQ

}  // namespace lamem::msg

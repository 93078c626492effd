// The pipeline's topics: one name, type and QoS profile each.
// docs/ARCHITECTURE.md is the operator-facing copy of this table; keep both true.
#pragma once

#include "common/transport/transport.h"

namespace lamem::topics {

struct TopicSpec {
  const char* name;
  transport::Qos qos;
};

// robot -> encoder
inline constexpr TopicSpec kObservation{"lamem/observation", transport::Qos::kStream};
// encoder -> memory, reasoner
inline constexpr TopicSpec kEncodedObservation{"lamem/encoded_observation", transport::Qos::kStream};
// memory -> reasoner
inline constexpr TopicSpec kMemoryTokens{"lamem/memory_tokens", transport::Qos::kStream};
// reasoner -> action expert, memory (vault writes)
inline constexpr TopicSpec kActionTokens{"lamem/action_tokens", transport::Qos::kStream};
// action expert -> robot
inline constexpr TopicSpec kActionChunk{"lamem/action_chunk", transport::Qos::kStream};
// robot -> every stage
inline constexpr TopicSpec kEpisodeControl{"lamem/episode_control", transport::Qos::kControl};
// every stage -> robot, operators
inline constexpr TopicSpec kServiceError{"lamem/service_error", transport::Qos::kStream};
// memory -> operators (lamem-inspect)
inline constexpr TopicSpec kVaultState{"lamem/vault_state", transport::Qos::kState};
// memory replica -> its peers (same shard): a state transfer request
inline constexpr TopicSpec kMemorySyncRequest{"lamem/memory_sync_request", transport::Qos::kStream};
// memory replica -> the peer that asked: per-episode snapshots
inline constexpr TopicSpec kMemorySync{"lamem/memory_sync", transport::Qos::kStream};
// every stage -> operators, robot readiness checks
inline constexpr TopicSpec kHeartbeat{"lamem/heartbeat", transport::Qos::kState};

}  // namespace lamem::topics

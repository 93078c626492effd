// Per-MsgKind type plumbing for the Fast DDS backend: which plain message,
// generated wire type and generated TopicDataType belong to each MsgKind,
// and a TopicDataType wrapper that makes key hashing thread-safe.
//
// Why the wrapper: fastddsgen's getKey() serialises into a member buffer
// (m_keyBuffer, m_md5) of the one TopicDataType instance a participant shares
// between all its writers and readers of that type, so two threads writing
// keyed samples at once could hash each other's keys. GuardedType serialises
// getKey() with a mutex; serialize()/deserialize() keep no state and need none.
#pragma once

#include <mutex>
#include <utility>

#include "common/messages.h"
#include "common/transport/transport.h"
#include "fastdds/lamem.h"
#include "fastdds/lamemPubSubTypes.h"

namespace lamem::transport::fastdds {

template <class PubSub>
class GuardedType : public PubSub {
 public:
  bool getKey(void* data, eprosima::fastrtps::rtps::InstanceHandle_t* handle, bool force_md5 = false) override {
    std::lock_guard<std::mutex> lock(key_mutex_);
    return PubSub::getKey(data, handle, force_md5);
  }

 private:
  std::mutex key_mutex_;
};

// Compile-time triple for one MsgKind.
template <class M, class W, class P>
struct Kind {
  using Msg = M;
  using Wire = W;
  using PubSub = P;
};

// Calls f(Kind<...>{}) for `kind`; every f overload must return the same type.
template <class F>
auto DispatchKind(MsgKind kind, F&& f) {
#define LAMEM_KIND_CASE(T) \
  case MsgKind::k##T:      \
    return f(Kind<msg::T, wire::T, wire::T##PubSubType>{});
  switch (kind) {
    LAMEM_KIND_CASE(Observation)
    LAMEM_KIND_CASE(EncodedObservation)
    LAMEM_KIND_CASE(MemoryTokens)
    LAMEM_KIND_CASE(ActionTokens)
    LAMEM_KIND_CASE(ActionChunk)
    LAMEM_KIND_CASE(EpisodeControl)
    LAMEM_KIND_CASE(ServiceError)
    LAMEM_KIND_CASE(VaultState)
    LAMEM_KIND_CASE(Heartbeat)
    LAMEM_KIND_CASE(MemorySync)
  }
#undef LAMEM_KIND_CASE
  throw TransportError("fastdds: unknown MsgKind " + std::to_string(static_cast<int>(kind)));
}

inline constexpr MsgKind kAllKinds[] = {
    MsgKind::kObservation,    MsgKind::kEncodedObservation, MsgKind::kMemoryTokens,
    MsgKind::kActionTokens,   MsgKind::kActionChunk,        MsgKind::kEpisodeControl,
    MsgKind::kServiceError,   MsgKind::kVaultState,         MsgKind::kHeartbeat,
    MsgKind::kMemorySync,
};

}  // namespace lamem::transport::fastdds

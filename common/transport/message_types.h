// Compile-time list of every message type, for code that must handle all of
// them (echo/inspect tools, conformance tests):
//
//   ForEachMessageType([&](auto tag) { using T = typename decltype(tag)::type; ... });
#pragma once

#include "common/messages.h"
#include "common/transport/transport.h"

namespace lamem::transport {

template <class T> struct TypeTag { using type = T; };

template <class F>
void ForEachMessageType(F&& f) {
  f(TypeTag<msg::Observation>{});
  f(TypeTag<msg::EncodedObservation>{});
  f(TypeTag<msg::MemoryTokens>{});
  f(TypeTag<msg::ActionTokens>{});
  f(TypeTag<msg::ActionChunk>{});
  f(TypeTag<msg::EpisodeControl>{});
  f(TypeTag<msg::ServiceError>{});
  f(TypeTag<msg::VaultState>{});
  f(TypeTag<msg::Heartbeat>{});
  f(TypeTag<msg::MemorySync>{});
}

// "Observation", "EncodedObservation", ...: WireTypeName without the module.
const char* ShortTypeName(MsgKind kind);

}  // namespace lamem::transport

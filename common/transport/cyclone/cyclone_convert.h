// Conversions between lamem::msg structs and the idlc-generated C types of
// idl/lamem.idl (lamem.h, built by target lamem_idl_cyclone).
//
// ToWire() makes the wire struct BORROW the message's memory: sequences point
// at the msg's vectors (_release = false) and strings at its std::string
// buffers. No payload byte is copied; the serializer reads straight from the
// msg. The wire struct is valid only while the msg lives unchanged, and must
// never be handed to dds_sample_free().
//
// FromWire() deep-copies a received (loaned) wire sample into a msg, so the
// loan can be returned before the msg is used.
//
// WireOf<M> maps a msg type to its wire type and topic descriptor; the
// participant's writer/reader templates use it. Stateless; thread-safe.
#pragma once

#include <cstddef>

#include "common/messages.h"
#include "cyclone/lamem.h"

namespace lamem::transport::cyclone {

void ToWire(const msg::Observation& m, lamem_wire_Observation* w);
void ToWire(const msg::EncodedObservation& m, lamem_wire_EncodedObservation* w);
void ToWire(const msg::MemoryTokens& m, lamem_wire_MemoryTokens* w);
void ToWire(const msg::ActionTokens& m, lamem_wire_ActionTokens* w);
void ToWire(const msg::ActionChunk& m, lamem_wire_ActionChunk* w);
void ToWire(const msg::EpisodeControl& m, lamem_wire_EpisodeControl* w);
void ToWire(const msg::ServiceError& m, lamem_wire_ServiceError* w);
void ToWire(const msg::VaultState& m, lamem_wire_VaultState* w);
void ToWire(const msg::Heartbeat& m, lamem_wire_Heartbeat* w);
void ToWire(const msg::MemorySync& m, lamem_wire_MemorySync* w);

void FromWire(const lamem_wire_Observation& w, msg::Observation* m);
void FromWire(const lamem_wire_EncodedObservation& w, msg::EncodedObservation* m);
void FromWire(const lamem_wire_MemoryTokens& w, msg::MemoryTokens* m);
void FromWire(const lamem_wire_ActionTokens& w, msg::ActionTokens* m);
void FromWire(const lamem_wire_ActionChunk& w, msg::ActionChunk* m);
void FromWire(const lamem_wire_EpisodeControl& w, msg::EpisodeControl* m);
void FromWire(const lamem_wire_ServiceError& w, msg::ServiceError* m);
void FromWire(const lamem_wire_VaultState& w, msg::VaultState* m);
void FromWire(const lamem_wire_Heartbeat& w, msg::Heartbeat* m);
void FromWire(const lamem_wire_MemorySync& w, msg::MemorySync* m);

// An upper bound on the XCDR1 size of the message (payload bytes, string
// lengths, per-field overhead). Used to keep samples out of iceoryx chunks
// they cannot fit (see cyclone_participant.cc).
size_t SerializedSizeBound(const msg::Observation& m);
size_t SerializedSizeBound(const msg::EncodedObservation& m);
size_t SerializedSizeBound(const msg::MemoryTokens& m);
size_t SerializedSizeBound(const msg::ActionTokens& m);
size_t SerializedSizeBound(const msg::ActionChunk& m);
size_t SerializedSizeBound(const msg::EpisodeControl& m);
size_t SerializedSizeBound(const msg::ServiceError& m);
size_t SerializedSizeBound(const msg::VaultState& m);
size_t SerializedSizeBound(const msg::Heartbeat& m);
size_t SerializedSizeBound(const msg::MemorySync& m);

template <class M> struct WireOf;
#define LAMEM_CYCLONE_WIRE(T)                                                 \
  template <> struct WireOf<msg::T> {                                         \
    using type = lamem_wire_##T;                                              \
    static const dds_topic_descriptor_t* desc() { return &lamem_wire_##T##_desc; } \
  };
LAMEM_CYCLONE_WIRE(Observation)
LAMEM_CYCLONE_WIRE(EncodedObservation)
LAMEM_CYCLONE_WIRE(MemoryTokens)
LAMEM_CYCLONE_WIRE(ActionTokens)
LAMEM_CYCLONE_WIRE(ActionChunk)
LAMEM_CYCLONE_WIRE(EpisodeControl)
LAMEM_CYCLONE_WIRE(ServiceError)
LAMEM_CYCLONE_WIRE(VaultState)
LAMEM_CYCLONE_WIRE(Heartbeat)
LAMEM_CYCLONE_WIRE(MemorySync)
#undef LAMEM_CYCLONE_WIRE

}  // namespace lamem::transport::cyclone

// Picks the RTPS participant id of each Fast DDS participant.
//
// Why: with loopback-only discovery a participant finds its peers by probing
// the well-known unicast ports of participant ids 0..maxInitialPeersRange-1
// on 127.0.0.1. Fast DDS 2.9 hands out ids in a process monotonically, so a
// process that creates and destroys participants (tests, tools) soon gets
// ids >= 20 that nobody probes and discovery silently never happens.
// ParticipantIdLease instead takes the smallest id that is free in this
// process AND whose discovery/data ports nobody on the host holds (other
// lamem processes, Fast DDS or Cyclone, use the same RTPS port formula).
//
// Thread-safe. The lease is returned when the object is destroyed; destroy
// it only after the participant that used the id is deleted.
#pragma once

#include <cstdint>

namespace lamem::transport::fastdds {

class ParticipantIdLease {
 public:
  // Throws TransportError when every id up to kMaxParticipantId is taken.
  ParticipantIdLease(uint32_t domain_id, bool loopback_only);
  ~ParticipantIdLease();
  ParticipantIdLease(const ParticipantIdLease&) = delete;
  ParticipantIdLease& operator=(const ParticipantIdLease&) = delete;

  int32_t id() const { return id_; }
  // Keeps the id out of reach for the rest of the process: Fast DDS 2.9 keeps
  // the id of a participant whose creation failed (e.g. security refused its
  // certificate) registered, and the next participant given that id fails
  // with "RTPSParticipant with the same ID already exists".
  void Burn() { burned_ = true; }

  // Ids beyond the initial-peers range still work for multicast discovery
  // and for peers that discover us first, so the search goes a bit further.
  static constexpr int32_t kMaxParticipantId = 119;

 private:
  int32_t id_;
  bool burned_ = false;
};

}  // namespace lamem::transport::fastdds

// DiscoveryMonitor: what the DDS built-in discovery topics say is live on a
// domain (participants, and every writer and reader with its topic and type
// name), vendor-neutral. It backs `lamem-inspect graph|participants|topics`.
//
//   auto mon = transport::DiscoveryMonitor::Create(opts);  // opts as for Participant::Create
//   std::this_thread::sleep_for(2s);                       // discovery takes a moment
//   for (const auto& e : mon->Snapshot().endpoints) ...
//
// A monitor is a DDS participant of its own (named opts.participant_name),
// not a view of an existing Participant: Fast DDS 2.9 reports discovery only
// to a listener installed when the participant is created, and offers no
// query for what was discovered earlier. The monitor creates no endpoints,
// so it never matches or disturbs application traffic; other tools do see it
// as a participant (Snapshot() marks it `self`).
//
// Both backends read the standard DDSI-RTPS discovery data, so a monitor of
// either vendor sees the participants and endpoints of both (the vendor of a
// remote participant comes from the RTPS vendor id).
//
// Thread-safety: Snapshot() may be called from any thread while discovery
// callbacks update the monitor on backend threads.
#pragma once

#include <memory>
#include <string>
#include <vector>

#include "common/transport/transport.h"

namespace lamem::transport {

struct DiscoveredParticipant {
  std::string guid_prefix;  // 12 bytes as hex, "010f3a...": unique per participant
  std::string name;         // entity name the participant announced ("" when none)
  std::string vendor;       // "fastdds", "cyclone", other known DDS vendors, or "vendor 0xNNNN"
  bool self = false;        // the monitor's own participant
};

struct DiscoveredEndpoint {
  std::string guid;                  // 16 bytes as hex
  std::string participant_prefix;    // DiscoveredParticipant::guid_prefix of its owner
  bool is_writer = false;
  std::string topic;
  std::string type;                  // e.g. "lamem::wire::MemoryTokens"
  bool reliable = false;
  bool transient_local = false;      // transient-local or stronger durability
  std::vector<std::string> partitions;
};

struct DiscoverySnapshot {
  std::vector<DiscoveredParticipant> participants;  // sorted by name, then prefix
  std::vector<DiscoveredEndpoint> endpoints;        // sorted by topic, then writers first
};

class DiscoveryMonitor {
 public:
  // Throws TransportError when the vendor cannot create the participant.
  static std::unique_ptr<DiscoveryMonitor> Create(const Options& options);
  virtual ~DiscoveryMonitor() = default;

  // What is live right now. Endpoints of participants that left are dropped.
  virtual DiscoverySnapshot Snapshot() const = 0;
};

// Backend factories (common/transport/<vendor>/<vendor>_discovery.cc).
std::unique_ptr<DiscoveryMonitor> CreateFastDdsDiscoveryMonitor(const Options& options);
std::unique_ptr<DiscoveryMonitor> CreateCycloneDiscoveryMonitor(const Options& options);

// Helpers shared by the backends.
std::string HexBytes(const unsigned char* bytes, size_t n);
// RTPS vendor id (DDSI-RTPS 2.x §9.3.1.5, OMG's assigned list) -> name.
std::string DdsVendorName(unsigned char hi, unsigned char lo);
// Sorts as DiscoverySnapshot documents and drops endpoints whose participant
// is not in the list (their owner left or was never seen).
void Normalize(DiscoverySnapshot* s);

}  // namespace lamem::transport

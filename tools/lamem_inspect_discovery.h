// Text and JSON views of a transport::DiscoverySnapshot for
// `lamem-inspect graph|participants|topics`. Pure functions; thread-safe.
#pragma once

#include <string>

#include "common/transport/discovery.h"
#include "tools/lamem_inspect_format.h"

namespace lamem::inspect {

// Drops the monitor's own participant (and anything it owns).
transport::DiscoverySnapshot WithoutSelf(const transport::DiscoverySnapshot& s);

// A table: name, vendor, GUID prefix, writer and reader counts.
std::string FormatParticipants(const transport::DiscoverySnapshot& s);
// A table: topic, type(s), writer and reader participants.
std::string FormatTopics(const transport::DiscoverySnapshot& s);
// Per topic: every writer and reader with its participant, QoS and
// partitions, plus warnings for what will not match (two types on one
// topic; a transient-local reader of volatile writers; no peer at all).
std::string FormatGraph(const transport::DiscoverySnapshot& s);
Json SnapshotJson(const transport::DiscoverySnapshot& s);

}  // namespace lamem::inspect

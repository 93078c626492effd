#include "common/transport/fastdds/fastdds_qos.h"

#include <memory>

#include <fastdds/rtps/transport/UDPv4TransportDescriptor.h>
#include <fastdds/rtps/transport/shared_mem/SharedMemTransportDescriptor.h>
#include <fastrtps/utils/IPLocator.h>

#include "common/transport/security.h"

namespace lamem::transport::fastdds {

namespace dds = eprosima::fastdds::dds;
namespace rtps = eprosima::fastdds::rtps;
using eprosima::fastrtps::Duration_t;
using eprosima::fastrtps::rtps::IPLocator;
using eprosima::fastrtps::rtps::Locator_t;

namespace {

// 4 MiB socket buffers: with the default ~200 KB a 4 MB sample loses
// fragments and stalls on repair (measured, dds.md). Linux caps the request
// at net.core.{r,w}mem_max, which is 4 MiB on this host.
constexpr uint32_t kSocketBuffer = 4u << 20;
// One SHM segment holds every sample a participant has in flight; 32 MiB
// keeps a few 8 MB tensors plus small traffic without falling back to UDP.
constexpr uint32_t kShmSegment = 32u << 20;
// Participant ids 0..19 are probed on 127.0.0.1; the default 4 let only ~5
// participants find each other (dds.md).
constexpr uint32_t kMaxInitialPeersRange = 20;
// An instance cap that never trips (episode ids are keys) yet keeps Fast DDS's
// depth * max_instances history arithmetic positive.
constexpr int32_t kManyInstances = 1 << 20;

Locator_t Loopback() {
  Locator_t loc;  // UDPv4, port 0 = filled in by Fast DDS per participant id
  IPLocator::setIPv4(loc, 127, 0, 0, 1);
  return loc;
}

void ApplyProfile(Qos profile, dds::ReliabilityQosPolicy* rel, dds::DurabilityQosPolicy* dur,
                  dds::HistoryQosPolicy* hist, dds::ResourceLimitsQosPolicy* lim) {
  rel->kind = dds::RELIABLE_RELIABILITY_QOS;
  rel->max_blocking_time = Duration_t(1, 0);
  dur->kind = profile == Qos::kStream ? dds::VOLATILE_DURABILITY_QOS : dds::TRANSIENT_LOCAL_DURABILITY_QOS;
  hist->kind = dds::KEEP_LAST_HISTORY_QOS;
  hist->depth = profile == Qos::kState ? 1 : 16;
  lim->max_instances = kManyInstances;
  lim->max_samples_per_instance = hist->depth;
  lim->max_samples = dds::LENGTH_UNLIMITED;
  lim->allocated_samples = 16;
}

}  // namespace

const char* QosName(Qos profile) {
  switch (profile) {
    case Qos::kStream: return "stream";
    case Qos::kState: return "state";
    case Qos::kControl: return "control";
  }
  return "?";
}

dds::DomainParticipantQos ParticipantQos(const Options& o) {
  dds::DomainParticipantQos q = dds::PARTICIPANT_QOS_DEFAULT;
  q.name(o.participant_name);

  // Own transports instead of the builtin set, so shared memory is used only
  // when asked for and UDP gets large socket buffers in every mode.
  q.transport().use_builtin_transports = false;
  q.transport().send_socket_buffer_size = kSocketBuffer;
  q.transport().listen_socket_buffer_size = kSocketBuffer;
  if (o.shared_memory) {
    // In front of UDP: local peers get SHM, everything else falls back to UDP.
    auto shm = std::make_shared<rtps::SharedMemTransportDescriptor>();
    shm->segment_size(kShmSegment);
    q.transport().user_transports.push_back(shm);
  }
  auto udp = std::make_shared<rtps::UDPv4TransportDescriptor>();
  udp->sendBufferSize = kSocketBuffer;
  udp->receiveBufferSize = kSocketBuffer;
  udp->maxInitialPeersRange = kMaxInitialPeersRange;
  if (o.loopback_only) udp->interfaceWhiteList.push_back("127.0.0.1");
  q.transport().user_transports.push_back(udp);

  auto& builtin = q.wire_protocol().builtin;
  if (o.loopback_only) {
    // Unicast discovery on 127.0.0.1 only: explicit metatraffic unicast
    // locators suppress the default multicast ones, and initial peers replace
    // the multicast announcement address (0 multicast packets, dds.md).
    builtin.metatrafficUnicastLocatorList.push_back(Loopback());
    builtin.initialPeersList.push_back(Loopback());
  }
  if (!o.security_keystore.empty()) {
    // Fast DDS 2.9's names for the OMG builtin plugins and their files
    // (security.h resolves and checks the files first: fail closed).
    const SecurityFiles f = ResolveSecurity(o);
    auto& props = q.properties().properties();
    props.emplace_back("dds.sec.auth.plugin", "builtin.PKI-DH");
    props.emplace_back("dds.sec.auth.builtin.PKI-DH.identity_ca", f.identity_ca);
    props.emplace_back("dds.sec.auth.builtin.PKI-DH.identity_certificate", f.certificate);
    props.emplace_back("dds.sec.auth.builtin.PKI-DH.private_key", f.private_key);
    props.emplace_back("dds.sec.access.plugin", "builtin.Access-Permissions");
    props.emplace_back("dds.sec.access.builtin.Access-Permissions.permissions_ca", f.permissions_ca);
    props.emplace_back("dds.sec.access.builtin.Access-Permissions.governance", f.governance);
    props.emplace_back("dds.sec.access.builtin.Access-Permissions.permissions", f.permissions);
    props.emplace_back("dds.sec.crypto.plugin", "builtin.AES-GCM-GMAC");
  }
  // A crashed peer disappears after 3 s instead of Fast DDS's default 20 s.
  builtin.discovery_config.leaseDuration = Duration_t(3, 0);
  builtin.discovery_config.leaseDuration_announcementperiod = Duration_t(1, 0);
  return q;
}

dds::PublisherQos PublisherQos(const Options& o) {
  dds::PublisherQos q = dds::PUBLISHER_QOS_DEFAULT;
  for (const auto& p : o.partitions) q.partition().push_back(p.c_str());
  return q;
}

dds::SubscriberQos SubscriberQos(const Options& o) {
  dds::SubscriberQos q = dds::SUBSCRIBER_QOS_DEFAULT;
  for (const auto& p : o.partitions) q.partition().push_back(p.c_str());
  return q;
}

dds::DataWriterQos WriterQos(Qos profile) {
  dds::DataWriterQos q = dds::DATAWRITER_QOS_DEFAULT;
  ApplyProfile(profile, &q.reliability(), &q.durability(), &q.history(), &q.resource_limits());
  // Cyclone acknowledges only when it sees a heartbeat; Fast's default 3 s
  // period stalls acknowledgements and small-message flow for seconds.
  q.reliable_writer_qos().times.heartbeatPeriod = Duration_t(0, 50'000'000);
  // Payloads are unbounded sequences: fastddsgen's max size assumes 100
  // elements, so buffers must grow to the actual sample size.
  q.endpoint().history_memory_policy = eprosima::fastrtps::rtps::PREALLOCATED_WITH_REALLOC_MEMORY_MODE;
  q.data_sharing().off();  // needs bounded plain types; ours are neither
  return q;
}

dds::DataReaderQos ReaderQos(Qos profile) {
  dds::DataReaderQos q = dds::DATAREADER_QOS_DEFAULT;
  ApplyProfile(profile, &q.reliability(), &q.durability(), &q.history(), &q.resource_limits());
  q.endpoint().history_memory_policy = eprosima::fastrtps::rtps::PREALLOCATED_WITH_REALLOC_MEMORY_MODE;
  q.data_sharing().off();
  return q;
}

}  // namespace lamem::transport::fastdds

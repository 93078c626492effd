// Fast DDS 2.9 DiscoveryMonitor (common/transport/discovery.h).
//
// A DomainParticipant with the lamem loopback/transport QoS of every other
// Fast DDS participant (fastdds_qos.h) and a DomainParticipantListener
// installed at creation: Fast DDS reports SPDP (participants) and SEDP
// (writers, readers) discoveries only to that listener, and 2.9 has no
// builtin subscriber or get_discovered_* queries to ask later. The listener
// keeps the live set in maps under a mutex; callbacks run on Fast DDS's
// discovery threads.
#include <map>
#include <mutex>

#include <fastdds/dds/domain/DomainParticipant.hpp>
#include <fastdds/dds/domain/DomainParticipantFactory.hpp>
#include <fastdds/dds/domain/DomainParticipantListener.hpp>
#include <fastdds/rtps/builtin/data/ParticipantProxyData.h>
#include <fastdds/rtps/builtin/data/ReaderProxyData.h>
#include <fastdds/rtps/builtin/data/WriterProxyData.h>

#include "common/log.h"
#include "common/transport/discovery.h"
#include "common/transport/fastdds/fastdds_participant_id.h"
#include "common/transport/fastdds/fastdds_qos.h"

namespace lamem::transport {
namespace fastdds {
namespace {

namespace dds = eprosima::fastdds::dds;
namespace rtps = eprosima::fastrtps::rtps;

std::string PrefixHex(const rtps::GuidPrefix_t& p) { return HexBytes(p.value, rtps::GuidPrefix_t::size); }
std::string GuidHex(const rtps::GUID_t& g) {
  return PrefixHex(g.guidPrefix) + HexBytes(g.entityId.value, rtps::EntityId_t::size);
}

template <class Qos>
DiscoveredEndpoint MakeEndpoint(const rtps::GUID_t& guid, const std::string& topic, const std::string& type,
                                const Qos& q, bool is_writer) {
  DiscoveredEndpoint e;
  e.guid = GuidHex(guid);
  e.participant_prefix = PrefixHex(guid.guidPrefix);
  e.is_writer = is_writer;
  e.topic = topic;
  e.type = type;
  e.reliable = q.m_reliability.kind == dds::RELIABLE_RELIABILITY_QOS;
  e.transient_local = q.m_durability.kind != dds::VOLATILE_DURABILITY_QOS;
  e.partitions = q.m_partition.names();
  return e;
}

class Listener final : public dds::DomainParticipantListener {
 public:
  void on_participant_discovery(dds::DomainParticipant*, rtps::ParticipantDiscoveryInfo&& info) override {
    const std::string prefix = PrefixHex(info.info.m_guid.guidPrefix);
    std::lock_guard<std::mutex> lock(mu_);
    switch (info.status) {
      case rtps::ParticipantDiscoveryInfo::DISCOVERED_PARTICIPANT:
      case rtps::ParticipantDiscoveryInfo::CHANGED_QOS_PARTICIPANT: {
        DiscoveredParticipant p;
        p.guid_prefix = prefix;
        p.name = info.info.m_participantName.to_string();
        p.vendor = DdsVendorName(info.info.m_VendorId[0], info.info.m_VendorId[1]);
        participants_[prefix] = p;
        break;
      }
      default:  // REMOVED (clean exit) or DROPPED (lease expired): its endpoints go too
        participants_.erase(prefix);
        for (auto it = endpoints_.begin(); it != endpoints_.end();)
          it = it->second.participant_prefix == prefix ? endpoints_.erase(it) : std::next(it);
        break;
    }
  }

  void on_subscriber_discovery(dds::DomainParticipant*, rtps::ReaderDiscoveryInfo&& info) override {
    const auto& d = info.info;
    Update(info.status == rtps::ReaderDiscoveryInfo::REMOVED_READER,
           MakeEndpoint(d.guid(), d.topicName().to_string(), d.typeName().to_string(), d.m_qos, false));
  }

  void on_publisher_discovery(dds::DomainParticipant*, rtps::WriterDiscoveryInfo&& info) override {
    const auto& d = info.info;
    Update(info.status == rtps::WriterDiscoveryInfo::REMOVED_WRITER,
           MakeEndpoint(d.guid(), d.topicName().to_string(), d.typeName().to_string(), d.m_qos, true));
  }

  DiscoverySnapshot Snapshot() const {
    DiscoverySnapshot s;
    std::lock_guard<std::mutex> lock(mu_);
    for (const auto& [k, p] : participants_) s.participants.push_back(p);
    for (const auto& [k, e] : endpoints_) s.endpoints.push_back(e);
    return s;
  }

 private:
  void Update(bool removed, DiscoveredEndpoint e) {
    std::lock_guard<std::mutex> lock(mu_);
    if (removed) endpoints_.erase(e.guid);
    else endpoints_[e.guid] = std::move(e);
  }

  mutable std::mutex mu_;
  std::map<std::string, DiscoveredParticipant> participants_;  // by guid prefix
  std::map<std::string, DiscoveredEndpoint> endpoints_;        // by guid
};

class FastDiscoveryMonitor final : public DiscoveryMonitor {
 public:
  explicit FastDiscoveryMonitor(const Options& o) : id_(o.domain_id, o.loopback_only) {
    dds::DomainParticipantQos qos = ParticipantQos(o);
    qos.wire_protocol().participant_id = id_.id();
    participant_ = dds::DomainParticipantFactory::get_instance()->create_participant(o.domain_id, qos, &listener_);
    if (participant_ == nullptr)
      throw TransportError("fastdds: cannot create discovery participant on domain " + std::to_string(o.domain_id));
    self_.guid_prefix = PrefixHex(participant_->guid().guidPrefix);
    self_.name = o.participant_name;
    self_.vendor = "fastdds";
    self_.self = true;
    log::Get()->info("event=discovery_monitor vendor=fastdds domain={} participant_id={}", o.domain_id, id_.id());
  }

  ~FastDiscoveryMonitor() override {
    // Stops the discovery threads before listener_ (a member) is destroyed.
    if (dds::DomainParticipantFactory::get_instance()->delete_participant(participant_) != ReturnCode_t::RETCODE_OK)
      log::Get()->error("event=dds_teardown vendor=fastdds what=\"delete discovery participant failed\"");
  }

  DiscoverySnapshot Snapshot() const override {
    DiscoverySnapshot s = listener_.Snapshot();
    s.participants.push_back(self_);  // Fast DDS does not report a participant to itself
    Normalize(&s);
    return s;
  }

 private:
  ParticipantIdLease id_;  // released after the participant is deleted (member order)
  Listener listener_;
  dds::DomainParticipant* participant_ = nullptr;
  DiscoveredParticipant self_;
};

}  // namespace
}  // namespace fastdds

std::unique_ptr<DiscoveryMonitor> CreateFastDdsDiscoveryMonitor(const Options& options) {
  return std::make_unique<fastdds::FastDiscoveryMonitor>(options);
}

}  // namespace lamem::transport

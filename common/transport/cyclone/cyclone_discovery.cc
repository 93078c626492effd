// Cyclone DDS 0.10 DiscoveryMonitor (common/transport/discovery.h).
//
// A participant on the lamem domain configuration (cyclone_domain.h, shared
// with any lamem Cyclone participant of the process) and one reader per
// built-in topic: DCPSParticipant, DCPSPublication, DCPSSubscription.
// Cyclone's built-in readers always hold the current discovery state (a new
// reader gets every entity already known, local ones included), so
// Snapshot() simply reads the alive instances; nothing is cached here.
// Thread-safety: Cyclone entities are thread-safe and dds_read() does not
// change what a later read returns.
#include <cstring>
#include <memory>

#include <dds/dds.h>

#include "common/log.h"
#include "common/transport/cyclone/cyclone_domain.h"
#include "common/transport/cyclone/cyclone_security.h"
#include "common/transport/discovery.h"

namespace lamem::transport {
namespace cyclone {
namespace {

// Samples read per built-in topic in one Snapshot(); far above any lamem
// deployment (a pipeline has ~10 participants and ~40 endpoints).
constexpr uint32_t kMaxSamples = 4096;

std::string Prefix(const dds_guid_t& g) { return HexBytes(g.v, 12); }

// Calls f(sample) for every alive, valid sample of a built-in reader.
template <class Sample, class F>
void ReadAlive(dds_entity_t reader, F&& f) {
  std::unique_ptr<void*[]> buf(new void*[kMaxSamples]());
  std::unique_ptr<dds_sample_info_t[]> info(new dds_sample_info_t[kMaxSamples]);
  const dds_return_t n = dds_read_mask(reader, buf.get(), info.get(), kMaxSamples, kMaxSamples,
                                       DDS_ANY_SAMPLE_STATE | DDS_ANY_VIEW_STATE | DDS_ALIVE_INSTANCE_STATE);
  if (n < 0) {
    log::Get()->warn("event=discovery_read_failed vendor=cyclone what=\"{}\"", dds_strretcode(n));
    return;
  }
  for (dds_return_t i = 0; i < n; ++i)
    if (info[i].valid_data) f(*static_cast<const Sample*>(buf[i]));
  dds_return_loan(reader, buf.get(), n);
}

std::string EntityName(const dds_qos_t* q) {
  char* name = nullptr;
  if (q == nullptr || !dds_qget_entity_name(q, &name) || name == nullptr) return "";
  std::string s = name;
  dds_free(name);
  return s;
}

DiscoveredEndpoint ToEndpoint(const dds_builtintopic_endpoint_t& s, bool is_writer) {
  DiscoveredEndpoint e;
  e.guid = HexBytes(s.key.v, 16);
  e.participant_prefix = Prefix(s.participant_key);
  e.is_writer = is_writer;
  e.topic = s.topic_name ? s.topic_name : "";
  e.type = s.type_name ? s.type_name : "";
  if (s.qos) {
    dds_reliability_kind_t rel;
    dds_duration_t blocking;
    if (dds_qget_reliability(s.qos, &rel, &blocking)) e.reliable = rel == DDS_RELIABILITY_RELIABLE;
    dds_durability_kind_t dur;
    if (dds_qget_durability(s.qos, &dur)) e.transient_local = dur != DDS_DURABILITY_VOLATILE;
    uint32_t n = 0;
    char** ps = nullptr;
    if (dds_qget_partition(s.qos, &n, &ps)) {
      for (uint32_t i = 0; i < n; ++i) {
        e.partitions.emplace_back(ps[i]);
        dds_free(ps[i]);
      }
      dds_free(ps);
    }
  }
  return e;
}

class CycloneDiscoveryMonitor final : public DiscoveryMonitor {
 public:
  explicit CycloneDiscoveryMonitor(const Options& o) {
    domain_ = DomainRef::Acquire(o.domain_id, DomainXml(o), SecurityKey(o));
    dds_qos_t* q = dds_create_qos();
    dds_qset_entity_name(q, o.participant_name.c_str());
    try {
      if (!o.security_keystore.empty()) AddSecurityQos(o, q);
    } catch (...) {
      dds_delete_qos(q);
      throw;
    }
    participant_ = dds_create_participant(static_cast<dds_domainid_t>(o.domain_id), q, nullptr);
    dds_delete_qos(q);
    if (participant_ < 0)
      throw TransportError("cyclone: cannot create discovery participant on domain " + std::to_string(o.domain_id) +
                           ": " + dds_strretcode(participant_));
    participants_ = dds_create_reader(participant_, DDS_BUILTIN_TOPIC_DCPSPARTICIPANT, nullptr, nullptr);
    writers_ = dds_create_reader(participant_, DDS_BUILTIN_TOPIC_DCPSPUBLICATION, nullptr, nullptr);
    readers_ = dds_create_reader(participant_, DDS_BUILTIN_TOPIC_DCPSSUBSCRIPTION, nullptr, nullptr);
    dds_guid_t self;
    if (participants_ < 0 || writers_ < 0 || readers_ < 0 || dds_get_guid(participant_, &self) != DDS_RETCODE_OK) {
      dds_delete(participant_);
      throw TransportError("cyclone: cannot create built-in topic readers");
    }
    self_prefix_ = Prefix(self);
    log::Get()->info("event=discovery_monitor vendor=cyclone domain={}", o.domain_id);
  }

  ~CycloneDiscoveryMonitor() override { dds_delete(participant_); }  // and its readers

  DiscoverySnapshot Snapshot() const override {
    DiscoverySnapshot s;
    ReadAlive<dds_builtintopic_participant_t>(participants_, [&](const dds_builtintopic_participant_t& p) {
      DiscoveredParticipant d;
      d.guid_prefix = Prefix(p.key);
      d.name = EntityName(p.qos);
      // DDSI-RTPS 2.x §8.2.4.2: a GUID prefix starts with the vendor id, which
      // Cyclone and Fast DDS both follow; Cyclone's C API exposes no other.
      d.vendor = DdsVendorName(p.key.v[0], p.key.v[1]);
      d.self = d.guid_prefix == self_prefix_;
      s.participants.push_back(std::move(d));
    });
    ReadAlive<dds_builtintopic_endpoint_t>(
        writers_, [&](const dds_builtintopic_endpoint_t& e) { s.endpoints.push_back(ToEndpoint(e, true)); });
    ReadAlive<dds_builtintopic_endpoint_t>(
        readers_, [&](const dds_builtintopic_endpoint_t& e) { s.endpoints.push_back(ToEndpoint(e, false)); });
    Normalize(&s);
    return s;
  }

 private:
  std::unique_ptr<DomainRef> domain_;  // declared first: released after the participant is deleted
  dds_entity_t participant_ = 0;
  dds_entity_t participants_ = 0, writers_ = 0, readers_ = 0;
  std::string self_prefix_;
};

}  // namespace
}  // namespace cyclone

std::unique_ptr<DiscoveryMonitor> CreateCycloneDiscoveryMonitor(const Options& options) {
  return std::make_unique<cyclone::CycloneDiscoveryMonitor>(options);
}

}  // namespace lamem::transport

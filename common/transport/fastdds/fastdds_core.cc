#include "common/transport/fastdds/fastdds_core.h"

#include <mutex>

#include <fastdds/dds/domain/DomainParticipantFactory.hpp>
#include <fastdds/dds/log/Log.hpp>
#include <fastdds/dds/topic/TypeSupport.hpp>

#include "common/log.h"
#include "common/transport/fastdds/fastdds_qos.h"
#include "common/transport/fastdds/fastdds_types.h"

namespace lamem::transport::fastdds {

namespace dds = eprosima::fastdds::dds;

namespace {

// Fast DDS logs warnings to stdout by default (e.g. every SHM port it cannot
// open); lamem's own log carries everything an operator needs.
void QuietFastDdsLog() {
  static std::once_flag once;
  std::call_once(once, [] { dds::Log::SetVerbosity(dds::Log::Kind::Error); });
}

// Registration happens here, in the participant's constructor, before any
// endpoint (and so any Fast DDS callback thread) exists.
void RegisterType(dds::DomainParticipant* p, MsgKind kind) {
  DispatchKind(kind, [&](auto k) {
    dds::TypeSupport ts(new GuardedType<typename decltype(k)::PubSub>());
    ts->setName(WireTypeName(kind));
    // Cyclone DDS 0.10 rejects endpoints that announce XTypes type info.
    ts->auto_fill_type_information(false);
    ts->auto_fill_type_object(false);
    if (ts.register_type(p) != ReturnCode_t::RETCODE_OK)
      throw TransportError(std::string("fastdds: cannot register type ") + WireTypeName(kind));
    return 0;
  });
}

// Fast DDS 2.9 accepts any string, even "", as a topic name; other vendors
// and DDS tools do not. Reject what would not interoperate: empty, overlong,
// whitespace or control characters, and the partition/filter wildcards.
void CheckTopicName(const std::string& name) {
  bool ok = !name.empty() && name.size() <= 255;
  for (unsigned char c : name) ok = ok && c > 0x20 && c < 0x7f && std::string("*?[]").find(c) == std::string::npos;
  if (!ok) throw TransportError("fastdds: invalid topic name '" + name + "' (want 1-255 printable ASCII, no *?[])");
}

}  // namespace

Core::Core(const Options& o) : id_(o.domain_id, o.loopback_only) {
  QuietFastDdsLog();
  if (!o.security_keystore.empty())
    refusal_hint_ = " (security: identity '" + o.security_identity + "' may lack the permission for this topic)";
  auto* factory = dds::DomainParticipantFactory::get_instance();
  dds::DomainParticipantQos qos = ParticipantQos(o);
  qos.wire_protocol().participant_id = id_.id();
  participant_ = factory->create_participant(o.domain_id, qos);
  if (participant_ == nullptr) id_.Burn();
  if (participant_ == nullptr && !o.security_keystore.empty())
    throw TransportError("fastdds: security refused identity '" + o.security_identity + "' of keystore " +
                         o.security_keystore + " on domain " + std::to_string(o.domain_id) +
                         " (expired or not-yet-valid certificate (`lamem-keys list` shows end dates), certificate or permissions not signed by the "
                         "keystore's CA, or permissions that do not grant this domain; Fast DDS's error lines say "
                         "which); refusing to start");
  if (participant_ == nullptr)
    throw TransportError("fastdds: cannot create participant on domain " + std::to_string(o.domain_id) +
                         (o.shared_memory ? " (shared memory on)" : ""));
  try {
    for (MsgKind kind : kAllKinds) RegisterType(participant_, kind);
    publisher_ = participant_->create_publisher(PublisherQos(o));
    subscriber_ = participant_->create_subscriber(SubscriberQos(o));
    if (publisher_ == nullptr || subscriber_ == nullptr)
      throw TransportError("fastdds: cannot create publisher/subscriber (bad partition names?)");
  } catch (...) {
    Destroy();
    throw;
  }
  log::Get()->info("event=dds_participant vendor=fastdds domain={} participant_id={} loopback_only={} shm={} "
                   "partitions={} security={}",
                   o.domain_id, id_.id(), o.loopback_only, o.shared_memory, o.partitions.size(),
                   o.security_keystore.empty() ? "off" : "identity:" + o.security_identity);
}

Core::~Core() { Destroy(); }

void Core::Destroy() {
  if (participant_ == nullptr) return;
  // Endpoints are gone (they hold this Core); topics and the two
  // publisher/subscriber entities remain.
  if (participant_->delete_contained_entities() != ReturnCode_t::RETCODE_OK)
    log::Get()->error("event=dds_teardown vendor=fastdds what=\"delete_contained_entities failed\"");
  if (dds::DomainParticipantFactory::get_instance()->delete_participant(participant_) != ReturnCode_t::RETCODE_OK)
    log::Get()->error("event=dds_teardown vendor=fastdds what=\"delete_participant failed\"");
  participant_ = nullptr;
}

dds::Topic* Core::AcquireTopic(const std::string& name, MsgKind kind) {
  CheckTopicName(name);
  std::lock_guard<std::mutex> lock(mu_);
  auto it = topics_.find(name);
  if (it != topics_.end()) {
    if (it->second.kind != kind)
      throw TransportError("fastdds: topic '" + name + "' already carries " + WireTypeName(it->second.kind) +
                           ", not " + WireTypeName(kind));
    ++it->second.refs;
    return it->second.topic;
  }
  dds::Topic* t = participant_->create_topic(name, WireTypeName(kind), dds::TOPIC_QOS_DEFAULT);
  if (t == nullptr) throw TransportError("fastdds: cannot create topic '" + name + "'");
  topics_[name] = TopicEntry{t, kind, 1};
  return t;
}

void Core::ReleaseTopic(const std::string& name) {
  std::lock_guard<std::mutex> lock(mu_);
  auto it = topics_.find(name);
  if (it == topics_.end() || --it->second.refs > 0) return;
  if (participant_->delete_topic(it->second.topic) != ReturnCode_t::RETCODE_OK)
    log::Get()->error("event=dds_teardown vendor=fastdds topic={} what=\"delete_topic failed\"", name);
  topics_.erase(it);
}

}  // namespace lamem::transport::fastdds

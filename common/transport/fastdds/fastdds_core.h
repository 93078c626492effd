// The DDS entities one FastDdsParticipant owns: the DomainParticipant, one
// Publisher and one Subscriber (carrying Options::partitions), every lamem
// type registered once, and the topics its endpoints share.
//
// Ownership: FastDdsParticipant and each writer/reader it creates hold a
// shared_ptr<Core>, so the DomainParticipant is deleted only after its last
// endpoint, even if a caller destroys them out of order.
// Thread-safety: all methods may be called from any thread.
#pragma once

#include <map>
#include <memory>
#include <mutex>
#include <string>

#include <fastdds/dds/domain/DomainParticipant.hpp>
#include <fastdds/dds/publisher/Publisher.hpp>
#include <fastdds/dds/subscriber/Subscriber.hpp>
#include <fastdds/dds/topic/Topic.hpp>

#include "common/transport/fastdds/fastdds_participant_id.h"
#include "common/transport/transport.h"

namespace lamem::transport::fastdds {

class Core {
 public:
  // Creates the participant and registers all types; throws TransportError.
  explicit Core(const Options& options);
  ~Core();
  Core(const Core&) = delete;
  Core& operator=(const Core&) = delete;

  // The topic `name` of type WireTypeName(kind), created on first use and
  // shared by later endpoints; throws TransportError when `name` already
  // carries another type or Fast DDS refuses the name.
  eprosima::fastdds::dds::Topic* AcquireTopic(const std::string& name, MsgKind kind);
  // Drops one reference; the topic is deleted with its last endpoint.
  void ReleaseTopic(const std::string& name);

  eprosima::fastdds::dds::Publisher* publisher() const { return publisher_; }
  // Why an endpoint may be refused, for error messages ("" without security).
  const std::string& refusal_hint() const { return refusal_hint_; }
  eprosima::fastdds::dds::Subscriber* subscriber() const { return subscriber_; }

 private:
  struct TopicEntry {
    eprosima::fastdds::dds::Topic* topic = nullptr;
    MsgKind kind;
    int refs = 0;
  };
  void Destroy();

  ParticipantIdLease id_;  // released after participant_ is deleted (member order)
  eprosima::fastdds::dds::DomainParticipant* participant_ = nullptr;
  eprosima::fastdds::dds::Publisher* publisher_ = nullptr;
  eprosima::fastdds::dds::Subscriber* subscriber_ = nullptr;
  std::string refusal_hint_;
  std::mutex mu_;  // guards topics_
  std::map<std::string, TopicEntry> topics_;
};

}  // namespace lamem::transport::fastdds

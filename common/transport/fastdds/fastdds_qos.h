// QoS for the Fast DDS backend, derived from lamem's transport Options and
// Qos profiles (common/transport/transport.h). Pure functions; thread-safe.
//
// Interop with Cyclone DDS 0.10 shapes several choices (docs in dds.md facts):
// a 50 ms writer heartbeat because Cyclone acknowledges only on heartbeats,
// and reader/writer profiles that are identical on both vendors.
#pragma once

#include <fastdds/dds/domain/qos/DomainParticipantQos.hpp>
#include <fastdds/dds/publisher/qos/DataWriterQos.hpp>
#include <fastdds/dds/publisher/qos/PublisherQos.hpp>
#include <fastdds/dds/subscriber/qos/DataReaderQos.hpp>
#include <fastdds/dds/subscriber/qos/SubscriberQos.hpp>

#include "common/transport/transport.h"

namespace lamem::transport::fastdds {

// Transports, discovery locators and lease durations for `o`.
eprosima::fastdds::dds::DomainParticipantQos ParticipantQos(const Options& o);
eprosima::fastdds::dds::PublisherQos PublisherQos(const Options& o);
eprosima::fastdds::dds::SubscriberQos SubscriberQos(const Options& o);
eprosima::fastdds::dds::DataWriterQos WriterQos(Qos profile);
eprosima::fastdds::dds::DataReaderQos ReaderQos(Qos profile);
const char* QosName(Qos profile);

}  // namespace lamem::transport::fastdds

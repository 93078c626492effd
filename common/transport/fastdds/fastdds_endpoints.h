// Fast DDS implementations of RawWriter / RawReader for one MsgKind K
// (a Kind<Msg, Wire, PubSub> from fastdds_types.h).
//
// FastWriter: Write() converts to the wire type on the caller's stack and
// hands it to DataWriter::write, which is thread-safe; any thread may write.
// FastReader: Fast DDS calls its listener on a transport receive thread (UDP
// and SHM each have their own), so delivery is serialised by a mutex: one
// sample at a time per reader. The destructor takes that mutex to mark the
// reader dead, which waits out a running callback, then detaches the
// listener and deletes the DataReader: no callback can follow. Do not destroy
// a reader from inside its own callback (it would wait on itself).
#pragma once

#include <atomic>
#include <memory>
#include <mutex>
#include <string>
#include <utility>

#include <fastdds/dds/core/status/StatusMask.hpp>
#include <fastdds/dds/publisher/DataWriter.hpp>
#include <fastdds/dds/publisher/DataWriterListener.hpp>
#include <fastdds/dds/subscriber/DataReader.hpp>
#include <fastdds/dds/subscriber/DataReaderListener.hpp>
#include <fastdds/dds/subscriber/SampleInfo.hpp>

#include "common/log.h"
#include "common/transport/fastdds/fastdds_convert.h"
#include "common/transport/fastdds/fastdds_core.h"
#include "common/transport/fastdds/fastdds_qos.h"
#include "common/transport/transport.h"

namespace lamem::transport::fastdds {

template <class K>
class FastWriter final : public RawWriter {
 public:
  FastWriter(std::shared_ptr<Core> core, MsgKind kind, const std::string& topic, Qos qos)
      : core_(std::move(core)), topic_name_(topic), topic_(core_->AcquireTopic(topic, kind)) {
    namespace dds = eprosima::fastdds::dds;
    writer_ = core_->publisher()->create_datawriter(
        topic_, WriterQos(qos), &listener_,
        dds::StatusMask::publication_matched() << dds::StatusMask::offered_incompatible_qos());
    if (writer_ == nullptr) {
      core_->ReleaseTopic(topic_name_);
      throw TransportError("fastdds: cannot create writer on '" + topic + "' (qos " + QosName(qos) + ")" +
                           core_->refusal_hint());
    }
    listener_.topic = topic;
  }
  ~FastWriter() override {
    writer_->set_listener(nullptr);
    if (core_->publisher()->delete_datawriter(writer_) != ReturnCode_t::RETCODE_OK)
      log::Get()->error("event=dds_teardown vendor=fastdds topic={} what=\"delete_datawriter failed\"", topic_name_);
    core_->ReleaseTopic(topic_name_);
  }

  bool Write(const void* msg) override {
    if (msg == nullptr) {
      log::Get()->error("event=dds_write_failed vendor=fastdds topic={} what=\"null message\"", topic_name_);
      return false;
    }
    typename K::Wire w;
    ToWire(*static_cast<const typename K::Msg*>(msg), &w);
    ReturnCode_t rc = writer_->write(&w, eprosima::fastdds::dds::HANDLE_NIL);
    if (rc != ReturnCode_t::RETCODE_OK) {
      log::Get()->error("event=dds_write_failed vendor=fastdds topic={} retcode={}", topic_name_, rc());
      return false;
    }
    return true;
  }
  int MatchedReaders() const override { return listener_.matched.load(); }

 private:
  struct Listener : eprosima::fastdds::dds::DataWriterListener {
    std::atomic<int> matched{0};
    std::string topic;
    void on_publication_matched(eprosima::fastdds::dds::DataWriter*,
                                const eprosima::fastdds::dds::PublicationMatchedStatus& s) override {
      matched.store(s.current_count);
    }
    void on_offered_incompatible_qos(eprosima::fastdds::dds::DataWriter*,
                                     const eprosima::fastdds::dds::OfferedIncompatibleQosStatus& s) override {
      log::Get()->warn("event=dds_incompatible_qos vendor=fastdds side=writer topic={} policy_id={}", topic,
                       s.last_policy_id);
    }
  };

  std::shared_ptr<Core> core_;
  std::string topic_name_;
  eprosima::fastdds::dds::Topic* topic_;
  Listener listener_;  // outlives writer_ (deleted in the destructor body)
  eprosima::fastdds::dds::DataWriter* writer_ = nullptr;
};

template <class K>
class FastReader final : public RawReader {
 public:
  // `cb` must already be exception-safe (Participant::InvokeGuarded).
  FastReader(std::shared_ptr<Core> core, MsgKind kind, const std::string& topic, Qos qos, RawCallback cb)
      : core_(std::move(core)), topic_name_(topic), topic_(core_->AcquireTopic(topic, kind)) {
    namespace dds = eprosima::fastdds::dds;
    listener_.cb = std::move(cb);
    listener_.topic = topic;
    reader_ = core_->subscriber()->create_datareader(
        topic_, ReaderQos(qos), &listener_,
        dds::StatusMask::data_available() << dds::StatusMask::subscription_matched()
                                          << dds::StatusMask::requested_incompatible_qos());
    if (reader_ == nullptr) {
      core_->ReleaseTopic(topic_name_);
      throw TransportError("fastdds: cannot create reader on '" + topic + "' (qos " + QosName(qos) + ")" +
                           core_->refusal_hint());
    }
  }
  ~FastReader() override {
    {
      std::lock_guard<std::mutex> lock(listener_.mu);  // waits for a running callback
      listener_.alive = false;
    }
    reader_->set_listener(nullptr);
    if (core_->subscriber()->delete_datareader(reader_) != ReturnCode_t::RETCODE_OK)
      log::Get()->error("event=dds_teardown vendor=fastdds topic={} what=\"delete_datareader failed\"", topic_name_);
    core_->ReleaseTopic(topic_name_);
  }

  int MatchedWriters() const override { return listener_.matched.load(); }

 private:
  struct Listener : eprosima::fastdds::dds::DataReaderListener {
    RawCallback cb;
    std::string topic;
    std::mutex mu;
    bool alive = true;  // guarded by mu
    std::atomic<int> matched{0};

    void on_data_available(eprosima::fastdds::dds::DataReader* r) override {
      std::lock_guard<std::mutex> lock(mu);
      if (!alive) return;
      // Take everything queued: one notification may stand for many samples.
      try {
        typename K::Wire w;
        eprosima::fastdds::dds::SampleInfo info;
        while (r->take_next_sample(&w, &info) == ReturnCode_t::RETCODE_OK) {
          if (!info.valid_data) continue;  // dispose / unregister notices
          typename K::Msg m;
          FromWire(std::move(w), &m);
          cb(&m);
        }
      } catch (const std::exception& e) {  // conversion (e.g. bad_alloc); never into Fast DDS
        log::Get()->error("event=dds_receive_failed vendor=fastdds topic={} what=\"{}\"", topic, e.what());
      }
    }
    void on_subscription_matched(eprosima::fastdds::dds::DataReader*,
                                 const eprosima::fastdds::dds::SubscriptionMatchedStatus& s) override {
      matched.store(s.current_count);
    }
    void on_requested_incompatible_qos(eprosima::fastdds::dds::DataReader*,
                                       const eprosima::fastdds::dds::RequestedIncompatibleQosStatus& s) override {
      log::Get()->warn("event=dds_incompatible_qos vendor=fastdds side=reader topic={} policy_id={}", topic,
                       s.last_policy_id);
    }
  };

  std::shared_ptr<Core> core_;
  std::string topic_name_;
  eprosima::fastdds::dds::Topic* topic_;
  Listener listener_;  // outlives reader_ (deleted in the destructor body)
  eprosima::fastdds::dds::DataReader* reader_ = nullptr;
};

}  // namespace lamem::transport::fastdds

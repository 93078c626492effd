// Cyclone DDS 0.10 (C API) backend of common/transport/transport.h.
//
// One CycloneParticipant = one dds participant with one publisher and one
// subscriber that carry Options::partitions. Each writer/reader owns its own
// topic entity (Cyclone allows several per name) so endpoints are
// independent. Type and topic names match the Fast DDS backend exactly
// ("lamem::wire::<Name>", the caller's topic string), which is what lets the
// two vendors exchange every message.
//
// Threading: Cyclone entities are thread-safe, so Write() needs no lock of
// ours. Cyclone runs a reader's on_data_available listener exclusively (one
// invocation at a time per reader) and dds_delete() on a reader waits for a
// running invocation and disables the listener, which gives the contract of
// transport.h: one sample at a time per reader, and no callback after the
// reader is destroyed. Caveat: an in-process writer delivers to in-process
// readers on the writing thread, so a callback must not write to a topic that
// loops back to its own reader in this process (it would wait on itself).
//
// Shared memory (Options::shared_memory, measured with Cyclone 0.10.2 and
// iceoryx 2.0.3 from Debian): iceoryx does NOT need fixed-size types here;
// Cyclone serializes variable-size samples into the chunk, and it works
// across processes (1 MB round trip ~0.3-0.6 ms vs ~1-5 ms over loopback UDP
// on the loaded 2-core dev VM). Two hazards are handled: with no RouDi the
// process would abort after ~60 s (DomainXml() refuses up front), and a
// sample larger than RouDi's largest mempool chunk aborts the process inside
// iceoryx (Write() refuses such a sample; see IoxMaxSampleBytes()). The
// built-in RouDi config stops at 4 MiB chunks: multi-MB tensors need
// `iox-roudi -c <toml>` with bigger ones and LAMEM_IOX_MAX_CHUNK_BYTES.
// Shared memory only ever carries Cyclone<->Cyclone traffic on one host;
// Fast DDS peers still get UDP.
//
// Large samples and the heap: see resident_heap.h (a 1 MB cross-process round
// trip took ~23 ms with glibc's default malloc settings on the dev VM, ~1 ms
// with large buffers kept resident).
#include <atomic>
#include <cstring>
#include <string>
#include <utility>
#include <vector>

#include <dds/dds.h>
#include <dds/ddsc/dds_loan_api.h>

#include "common/log.h"
#include "common/transport/cyclone/cyclone_convert.h"
#include "common/transport/cyclone/cyclone_domain.h"
#include "common/transport/cyclone/cyclone_security.h"
#include "common/transport/cyclone/resident_heap.h"
#include "common/transport/transport.h"

namespace lamem::transport {
namespace cyclone {
namespace {

// Owns a dds_qos_t.
struct QosPtr {
  dds_qos_t* q = dds_create_qos();
  ~QosPtr() { dds_delete_qos(q); }
  QosPtr() = default;
  QosPtr(const QosPtr&) = delete;
  QosPtr& operator=(const QosPtr&) = delete;
};

// The three profiles of transport.h, for readers and writers alike (a reader
// requesting no more than the writer offers is what makes them match).
void FillEndpointQos(Qos profile, dds_qos_t* q) {
  // A reliable writer blocks up to this long when the readers' queues are
  // full before Write() fails; generous so a slow consumer of multi-MB
  // tensors does not make writes fail spuriously.
  dds_qset_reliability(q, DDS_RELIABILITY_RELIABLE, DDS_SECS(1));
  switch (profile) {
    case Qos::kStream:
      dds_qset_durability(q, DDS_DURABILITY_VOLATILE);
      dds_qset_history(q, DDS_HISTORY_KEEP_LAST, 16);
      break;
    case Qos::kState:
    case Qos::kControl: {
      const int depth = profile == Qos::kState ? 1 : 16;
      dds_qset_durability(q, DDS_DURABILITY_TRANSIENT_LOCAL);
      dds_qset_history(q, DDS_HISTORY_KEEP_LAST, depth);
      // Cyclone keeps a transient-local writer's history for late joiners
      // per this durability-service history, per instance: without it a late
      // joiner of kControl would get only the last sample of each key.
      dds_qset_durability_service(q, 0, DDS_HISTORY_KEEP_LAST, depth, DDS_LENGTH_UNLIMITED, DDS_LENGTH_UNLIMITED,
                                  DDS_LENGTH_UNLIMITED);
      break;
    }
  }
}

std::string Rc(dds_return_t rc) { return dds_strretcode(rc); }

// Creates the topic every endpoint of message type M on `name` uses.
template <class M>
dds_entity_t CreateTopic(dds_entity_t participant, const std::string& name) {
  dds_entity_t t = dds_create_topic(participant, WireOf<M>::desc(), name.c_str(), nullptr, nullptr);
  if (t < 0)
    throw TransportError("cyclone: dds_create_topic('" + name + "', " + WireOf<M>::desc()->m_typename +
                         ") failed: " + Rc(t));
  return t;
}

template <class M>
class CycloneWriter final : public RawWriter {
 public:
  // max_sample_bytes > 0 when the domain has shared memory enabled.
  CycloneWriter(dds_entity_t publisher, const std::string& topic, Qos profile, size_t max_sample_bytes)
      : topic_name_(topic) {
    topic_ = CreateTopic<M>(dds_get_participant(publisher), topic);
    QosPtr qos;
    FillEndpointQos(profile, qos.q);
    writer_ = dds_create_writer(publisher, topic_, qos.q, nullptr);
    if (writer_ < 0) {
      dds_delete(topic_);
      throw TransportError("cyclone: dds_create_writer('" + topic + "') failed: " + Rc(writer_) +
                           (writer_ == DDS_RETCODE_NOT_ALLOWED_BY_SECURITY ? " (this identity's permissions do not grant "
                                                                             "publishing it)" : ""));
    }
    // Cyclone decides per writer whether it publishes through iceoryx (QoS
    // permitting); only those writers need the chunk-size guard.
    if (max_sample_bytes > 0 && dds_is_shared_memory_available(writer_)) shm_max_sample_ = max_sample_bytes;
  }
  ~CycloneWriter() override {
    dds_delete(writer_);
    dds_delete(topic_);
  }

  bool Write(const void* msg) override {
    const M& m = *static_cast<const M*>(msg);
    if (shm_max_sample_ > 0) {
      const size_t bound = SerializedSizeBound(m);
      if (bound > shm_max_sample_) {
        // iceoryx would abort the process for a chunk bigger than its
        // largest mempool; refuse this one sample instead.
        log::Get()->error(
            "event=write_failed vendor=cyclone topic={} reason=sample_exceeds_iceoryx_chunk bytes~{} max={} "
            "fix=\"run iox-roudi -c <config> with a mempool of larger chunks and set LAMEM_IOX_MAX_CHUNK_BYTES, "
            "or use shared_memory=false\"",
            topic_name_, bound, shm_max_sample_);
        return false;
      }
    }
    typename WireOf<M>::type wire;
    std::memset(&wire, 0, sizeof(wire));
    try {
      ToWire(m, &wire);  // borrows msg's buffers: no payload copy
    } catch (const std::exception& e) {
      log::Get()->error("event=write_failed vendor=cyclone topic={} what=\"{}\"", topic_name_, e.what());
      return false;
    }
    const dds_return_t rc = dds_write(writer_, &wire);
    if (rc != DDS_RETCODE_OK) {
      log::Get()->error("event=write_failed vendor=cyclone topic={} rc={}", topic_name_, Rc(rc));
      return false;
    }
    return true;
  }

  int MatchedReaders() const override {
    dds_publication_matched_status_t st{};
    if (dds_get_publication_matched_status(writer_, &st) != DDS_RETCODE_OK) return 0;
    return static_cast<int>(st.current_count);
  }

 private:
  std::string topic_name_;
  dds_entity_t topic_ = 0;
  dds_entity_t writer_ = 0;
  size_t shm_max_sample_ = 0;  // 0: the writer does not use iceoryx
};

using Deliver = std::function<void(void* msg)>;  // wraps Participant::InvokeGuarded

template <class M>
class CycloneReader final : public RawReader {
 public:
  CycloneReader(dds_entity_t subscriber, const std::string& topic, Qos profile, Deliver deliver)
      : topic_name_(topic), deliver_(std::move(deliver)) {
    topic_ = CreateTopic<M>(dds_get_participant(subscriber), topic);
    QosPtr qos;
    FillEndpointQos(profile, qos.q);
    dds_listener_t* listener = dds_create_listener(this);
    dds_lset_data_available(listener, &CycloneReader::OnDataAvailable);
    // The listener can fire inside dds_create_reader (transient-local history
    // of an in-process writer), before reader_ is assigned: Drain() uses the
    // handle Cyclone passes in, and *this is fully built by now.
    reader_ = dds_create_reader(subscriber, topic_, qos.q, listener);
    dds_delete_listener(listener);  // the reader keeps its own copy
    if (reader_ < 0) {
      dds_delete(topic_);
      throw TransportError("cyclone: dds_create_reader('" + topic + "') failed: " + Rc(reader_) +
                           (reader_ == DDS_RETCODE_NOT_ALLOWED_BY_SECURITY ? " (this identity's permissions do not grant "
                                                                             "subscribing to it)" : ""));
    }
  }
  ~CycloneReader() override {
    // Waits for a listener invocation in progress and disables the listener:
    // once this returns no callback runs.
    dds_delete(reader_);
    dds_delete(topic_);
  }

  int MatchedWriters() const override {
    dds_subscription_matched_status_t st{};
    if (dds_get_subscription_matched_status(reader_, &st) != DDS_RETCODE_OK) return 0;
    return static_cast<int>(st.current_count);
  }

 private:
  static void OnDataAvailable(dds_entity_t reader, void* arg) {
    // Nothing may propagate into Cyclone's thread.
    try {
      static_cast<CycloneReader*>(arg)->Drain(reader);
    } catch (const std::exception& e) {
      log::Get()->error("event=read_failed vendor=cyclone what=\"{}\"", e.what());
    } catch (...) {
      log::Get()->error("event=read_failed vendor=cyclone what=unknown");
    }
  }

  // Takes every available sample on loan, copies the valid ones out, returns
  // the loan, then runs the callbacks (so a slow callback never pins
  // Cyclone's buffers).
  void Drain(dds_entity_t reader) {
    constexpr int kBatch = 16;
    using Wire = typename WireOf<M>::type;
    for (;;) {
      void* samples[kBatch] = {};
      dds_sample_info_t infos[kBatch];
      const dds_return_t n = dds_take(reader, samples, infos, kBatch, kBatch);
      if (n < 0) {
        log::Get()->error("event=read_failed vendor=cyclone topic={} rc={}", topic_name_, Rc(n));
        return;
      }
      if (n == 0) return;
      std::vector<M> msgs;
      msgs.reserve(static_cast<size_t>(n));
      try {
        for (int i = 0; i < n; ++i) {
          if (!infos[i].valid_data) continue;  // dispose/unregister notifications carry no data
          msgs.emplace_back();
          FromWire(*static_cast<const Wire*>(samples[i]), &msgs.back());
        }
      } catch (...) {
        dds_return_loan(reader, samples, n);
        throw;
      }
      dds_return_loan(reader, samples, n);
      for (M& m : msgs) deliver_(&m);
      if (n < kBatch) return;
    }
  }

  std::string topic_name_;
  Deliver deliver_;
  dds_entity_t topic_ = 0;
  dds_entity_t reader_ = 0;
};

}  // namespace

class CycloneParticipant final : public Participant {
 public:
  explicit CycloneParticipant(const Options& o) : Participant(o) {
    KeepLargeBuffersResident();
    domain_ = DomainRef::Acquire(o.domain_id, DomainXml(o), SecurityKey(o));
    if (o.shared_memory) shm_max_sample_ = IoxMaxSampleBytes();
    QosPtr pqos;
    dds_qset_entity_name(pqos.q, o.participant_name.c_str());
    if (!o.security_keystore.empty()) AddSecurityQos(o, pqos.q);
    participant_ = dds_create_participant(static_cast<dds_domainid_t>(o.domain_id), pqos.q, nullptr);
    if (participant_ < 0 && !o.security_keystore.empty())
      throw TransportError("cyclone: security refused identity '" + o.security_identity + "' of keystore " +
                           o.security_keystore + " on domain " + std::to_string(o.domain_id) + ": " +
                           Rc(participant_) +
                           " (expired or not-yet-valid certificate (`lamem-keys list` shows end dates), certificate or permissions not signed by the "
                           "keystore's CA, or permissions that do not grant this domain; Cyclone's error lines say "
                           "which); refusing to start");
    if (participant_ < 0)
      throw TransportError("cyclone: dds_create_participant(domain " + std::to_string(o.domain_id) +
                           ") failed: " + Rc(participant_));
    QosPtr group;
    if (!o.partitions.empty()) {
      std::vector<const char*> names;
      for (const auto& p : o.partitions) names.push_back(p.c_str());
      dds_qset_partition(group.q, static_cast<uint32_t>(names.size()), names.data());
    }
    publisher_ = dds_create_publisher(participant_, group.q, nullptr);
    subscriber_ = dds_create_subscriber(participant_, group.q, nullptr);
    if (publisher_ < 0 || subscriber_ < 0) {
      dds_return_t rc = publisher_ < 0 ? publisher_ : subscriber_;
      dds_delete(participant_);
      throw TransportError("cyclone: creating publisher/subscriber failed: " + Rc(rc));
    }
    log::Get()->info("event=participant_created vendor=cyclone domain={} loopback_only={} shm={} partitions={} "
                     "security={}",
                     o.domain_id, o.loopback_only, o.shared_memory, o.partitions.size(),
                     o.security_keystore.empty() ? "off" : "identity:" + o.security_identity);
  }

  ~CycloneParticipant() override {
    dds_delete(participant_);  // also deletes publisher, subscriber and anything left in them
  }

 protected:
  std::unique_ptr<RawWriter> CreateRawWriter(MsgKind kind, const std::string& topic, Qos qos) override {
    switch (kind) {
      case MsgKind::kObservation: return MakeWriter<msg::Observation>(topic, qos);
      case MsgKind::kEncodedObservation: return MakeWriter<msg::EncodedObservation>(topic, qos);
      case MsgKind::kMemoryTokens: return MakeWriter<msg::MemoryTokens>(topic, qos);
      case MsgKind::kActionTokens: return MakeWriter<msg::ActionTokens>(topic, qos);
      case MsgKind::kActionChunk: return MakeWriter<msg::ActionChunk>(topic, qos);
      case MsgKind::kEpisodeControl: return MakeWriter<msg::EpisodeControl>(topic, qos);
      case MsgKind::kServiceError: return MakeWriter<msg::ServiceError>(topic, qos);
      case MsgKind::kVaultState: return MakeWriter<msg::VaultState>(topic, qos);
      case MsgKind::kHeartbeat: return MakeWriter<msg::Heartbeat>(topic, qos);
      case MsgKind::kMemorySync: return MakeWriter<msg::MemorySync>(topic, qos);
    }
    throw TransportError("cyclone: unknown message kind " + std::to_string(static_cast<int>(kind)));
  }

  std::unique_ptr<RawReader> CreateRawReader(MsgKind kind, const std::string& topic, Qos qos,
                                             RawCallback cb) override {
    Deliver deliver = [cb = std::move(cb), topic](void* m) { InvokeGuarded(cb, m, topic); };
    switch (kind) {
      case MsgKind::kObservation: return MakeReader<msg::Observation>(topic, qos, std::move(deliver));
      case MsgKind::kEncodedObservation: return MakeReader<msg::EncodedObservation>(topic, qos, std::move(deliver));
      case MsgKind::kMemoryTokens: return MakeReader<msg::MemoryTokens>(topic, qos, std::move(deliver));
      case MsgKind::kActionTokens: return MakeReader<msg::ActionTokens>(topic, qos, std::move(deliver));
      case MsgKind::kActionChunk: return MakeReader<msg::ActionChunk>(topic, qos, std::move(deliver));
      case MsgKind::kEpisodeControl: return MakeReader<msg::EpisodeControl>(topic, qos, std::move(deliver));
      case MsgKind::kServiceError: return MakeReader<msg::ServiceError>(topic, qos, std::move(deliver));
      case MsgKind::kVaultState: return MakeReader<msg::VaultState>(topic, qos, std::move(deliver));
      case MsgKind::kHeartbeat: return MakeReader<msg::Heartbeat>(topic, qos, std::move(deliver));
      case MsgKind::kMemorySync: return MakeReader<msg::MemorySync>(topic, qos, std::move(deliver));
    }
    throw TransportError("cyclone: unknown message kind " + std::to_string(static_cast<int>(kind)));
  }

 private:
  template <class M>
  std::unique_ptr<RawWriter> MakeWriter(const std::string& topic, Qos qos) {
    return std::make_unique<CycloneWriter<M>>(publisher_, topic, qos, shm_max_sample_);
  }
  template <class M>
  std::unique_ptr<RawReader> MakeReader(const std::string& topic, Qos qos, Deliver deliver) {
    return std::make_unique<CycloneReader<M>>(subscriber_, topic, qos, std::move(deliver));
  }

  std::unique_ptr<DomainRef> domain_;  // declared first: released after the participant is deleted
  dds_entity_t participant_ = 0;
  dds_entity_t publisher_ = 0;
  dds_entity_t subscriber_ = 0;
  size_t shm_max_sample_ = 0;  // see IoxMaxSampleBytes(); 0 without shared memory
};

}  // namespace cyclone

std::unique_ptr<Participant> CreateCycloneParticipant(const Options& options) {
  return std::make_unique<cyclone::CycloneParticipant>(options);
}

}  // namespace lamem::transport

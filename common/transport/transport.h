// The vendor-neutral transport every lamem service talks through.
//
//   auto p = transport::Participant::Create(opts);          // Fast DDS or Cyclone
//   auto w = p->CreateWriter<msg::Observation>("lamem/observation", Qos::kStream);
//   auto r = p->CreateReader<msg::ActionChunk>("lamem/action_chunk", Qos::kStream,
//                                               [](msg::ActionChunk&& c) { ... });
//
// Messages are the plain structs of common/messages.h; each backend converts
// them to its generated wire types (idl/lamem.idl). Topic and type names are
// identical across vendors, so a Fast DDS process and a Cyclone DDS process
// on the same domain exchange every message.
//
// Threading: a Participant and the writers/readers it creates may be used
// from any thread; Write() is thread-safe. Reader callbacks run on a backend
// thread, one sample at a time per reader, and must return quickly (hand work
// to a queue). An exception escaping a callback is caught and logged, never
// propagated into the DDS stack. Destroy readers and writers before their
// Participant; a destroyed reader never calls its callback again.
#pragma once

#include <chrono>
#include <cstdint>
#include <functional>
#include <memory>
#include <stdexcept>
#include <string>
#include <vector>

#include "common/messages.h"

namespace lamem::transport {

enum class Vendor { kFastDds, kCyclone };
const char* VendorName(Vendor v);            // "fastdds" / "cyclone"
Vendor ParseVendor(const std::string& name);  // throws TransportError on unknown

// QoS profiles. Every profile is reliable.
//  kStream : volatile, keep-last 16 per instance. Per-step data.
//  kState  : transient-local, keep-last 1 per instance. Late joiners get the
//            latest sample of every key (VaultState, Heartbeat).
//  kControl: transient-local, keep-last 16 per instance (EpisodeControl).
enum class Qos { kStream, kState, kControl };

struct Options {
  Vendor vendor = Vendor::kCyclone;
  uint32_t domain_id = 0;
  // Discovery and data on 127.0.0.1 only (the default). false = use every
  // interface and multicast discovery, for multi-host deployments.
  bool loopback_only = true;
  // Vendor shared memory: Fast DDS SHM transport (32 MiB segments); Cyclone
  // via iceoryx (needs a running iox-roudi). UDP is always available too.
  bool shared_memory = false;
  // DDS partitions for every reader and writer (empty = default partition).
  std::vector<std::string> partitions;
  std::string participant_name = "lamem";
  // DDS Security (docs/OPERATIONS.md "Security"): the `lamem-keys` keystore
  // and the identity in it this participant authenticates as, with that
  // identity's permissions. Empty keystore = plain DDS. Create() fails closed:
  // TransportError when the credentials are missing or the vendor refuses them.
  std::string security_keystore;
  std::string security_identity;
};

// Fills Options from the environment: LAMEM_DDS_VENDOR (fastdds|cyclone),
// LAMEM_DDS_DOMAIN, LAMEM_DDS_NETWORK (loopback|any), LAMEM_DDS_SHM (0|1),
// LAMEM_DDS_SECURITY (keystore dir), LAMEM_DDS_IDENTITY.
Options OptionsFromEnv(Options defaults = {});

class TransportError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

// One entry per message type of idl/lamem.idl.
enum class MsgKind {
  kObservation, kEncodedObservation, kMemoryTokens, kActionTokens, kActionChunk,
  kEpisodeControl, kServiceError, kVaultState, kHeartbeat, kMemorySync,
};
template <class T> struct KindOf;
#define LAMEM_KIND(T) template <> struct KindOf<msg::T> { static constexpr MsgKind value = MsgKind::k##T; };
LAMEM_KIND(Observation) LAMEM_KIND(EncodedObservation) LAMEM_KIND(MemoryTokens) LAMEM_KIND(ActionTokens)
LAMEM_KIND(ActionChunk) LAMEM_KIND(EpisodeControl) LAMEM_KIND(ServiceError) LAMEM_KIND(VaultState)
LAMEM_KIND(Heartbeat) LAMEM_KIND(MemorySync)
#undef LAMEM_KIND
const char* WireTypeName(MsgKind kind);  // "lamem::wire::Observation", ...

// Type-erased endpoints the backends implement. `msg` points at the plain
// struct of the endpoint's MsgKind.
class RawWriter {
 public:
  virtual ~RawWriter() = default;
  virtual bool Write(const void* msg) = 0;  // false on a DDS write failure
  virtual int MatchedReaders() const = 0;
};
class RawReader {
 public:
  virtual ~RawReader() = default;
  virtual int MatchedWriters() const = 0;
};
using RawCallback = std::function<void(void* msg)>;  // msg is owned by the caller; may be moved from

template <class T>
class Writer {
 public:
  explicit Writer(std::unique_ptr<RawWriter> raw) : raw_(std::move(raw)) {}
  bool Write(const T& m) { return raw_->Write(&m); }
  int MatchedReaders() const { return raw_->MatchedReaders(); }
  // Polls until at least n readers matched; false on timeout.
  bool WaitForReaders(int n, std::chrono::milliseconds timeout) const;

 private:
  std::unique_ptr<RawWriter> raw_;
};

template <class T>
class Reader {
 public:
  explicit Reader(std::unique_ptr<RawReader> raw) : raw_(std::move(raw)) {}
  int MatchedWriters() const { return raw_->MatchedWriters(); }
  bool WaitForWriters(int n, std::chrono::milliseconds timeout) const;

 private:
  std::unique_ptr<RawReader> raw_;
};

bool PollUntil(const std::function<bool()>& done, std::chrono::milliseconds timeout);

class Participant {
 public:
  // Throws TransportError when the vendor cannot create the participant (or,
  // with security on, cannot load or is refused its credentials). Logs a loud
  // warning for a multi-host network without security.
  static std::unique_ptr<Participant> Create(const Options& options);
  virtual ~Participant() = default;

  const Options& options() const { return options_; }

  template <class T>
  std::unique_ptr<Writer<T>> CreateWriter(const std::string& topic, Qos qos) {
    return std::make_unique<Writer<T>>(CreateRawWriter(KindOf<T>::value, topic, qos));
  }
  template <class T>
  std::unique_ptr<Reader<T>> CreateReader(const std::string& topic, Qos qos, std::function<void(T&&)> on_sample) {
    RawCallback cb = [f = std::move(on_sample)](void* m) { f(std::move(*static_cast<T*>(m))); };
    return std::make_unique<Reader<T>>(CreateRawReader(KindOf<T>::value, topic, qos, std::move(cb)));
  }

 protected:
  explicit Participant(Options options) : options_(std::move(options)) {}
  virtual std::unique_ptr<RawWriter> CreateRawWriter(MsgKind kind, const std::string& topic, Qos qos) = 0;
  // The backend must invoke `cb` through InvokeGuarded().
  virtual std::unique_ptr<RawReader> CreateRawReader(MsgKind kind, const std::string& topic, Qos qos,
                                                     RawCallback cb) = 0;
  // Calls cb(msg), catching and logging anything it throws.
  static void InvokeGuarded(const RawCallback& cb, void* msg, const std::string& topic);

 private:
  Options options_;
};

// Backend factories (one per vendor, in common/transport/<vendor>/).
std::unique_ptr<Participant> CreateFastDdsParticipant(const Options& options);
std::unique_ptr<Participant> CreateCycloneParticipant(const Options& options);

template <class T>
bool Writer<T>::WaitForReaders(int n, std::chrono::milliseconds timeout) const {
  return PollUntil([&] { return MatchedReaders() >= n; }, timeout);
}
template <class T>
bool Reader<T>::WaitForWriters(int n, std::chrono::milliseconds timeout) const {
  return PollUntil([&] { return MatchedWriters() >= n; }, timeout);
}

}  // namespace lamem::transport

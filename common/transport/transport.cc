#include "common/transport/transport.h"

#include <cstdlib>
#include <thread>

#include "common/log.h"
#include "common/transport/message_types.h"

namespace lamem::transport {

const char* VendorName(Vendor v) { return v == Vendor::kFastDds ? "fastdds" : "cyclone"; }

Vendor ParseVendor(const std::string& name) {
  if (name == "fastdds" || name == "fast" || name == "fastrtps") return Vendor::kFastDds;
  if (name == "cyclone" || name == "cyclonedds") return Vendor::kCyclone;
  throw TransportError("unknown DDS vendor '" + name + "' (expected fastdds or cyclone)");
}

Options OptionsFromEnv(Options o) {
  if (const char* v = std::getenv("LAMEM_DDS_VENDOR"); v && *v) o.vendor = ParseVendor(v);
  if (const char* d = std::getenv("LAMEM_DDS_DOMAIN"); d && *d) {
    char* end = nullptr;
    long id = std::strtol(d, &end, 10);
    if (*end != '\0' || id < 0 || id > 232) throw TransportError(std::string("bad LAMEM_DDS_DOMAIN '") + d + "'");
    o.domain_id = static_cast<uint32_t>(id);
  }
  if (const char* n = std::getenv("LAMEM_DDS_NETWORK"); n && *n) {
    std::string s = n;
    if (s == "loopback") o.loopback_only = true;
    else if (s == "any") o.loopback_only = false;
    else throw TransportError("bad LAMEM_DDS_NETWORK '" + s + "' (expected loopback or any)");
  }
  if (const char* s = std::getenv("LAMEM_DDS_SHM"); s && *s) o.shared_memory = std::string(s) == "1";
  if (const char* k = std::getenv("LAMEM_DDS_SECURITY"); k && *k) o.security_keystore = k;
  if (const char* i = std::getenv("LAMEM_DDS_IDENTITY"); i && *i) o.security_identity = i;
  return o;
}

const char* WireTypeName(MsgKind kind) {
  switch (kind) {
    case MsgKind::kObservation: return "lamem::wire::Observation";
    case MsgKind::kEncodedObservation: return "lamem::wire::EncodedObservation";
    case MsgKind::kMemoryTokens: return "lamem::wire::MemoryTokens";
    case MsgKind::kActionTokens: return "lamem::wire::ActionTokens";
    case MsgKind::kActionChunk: return "lamem::wire::ActionChunk";
    case MsgKind::kEpisodeControl: return "lamem::wire::EpisodeControl";
    case MsgKind::kServiceError: return "lamem::wire::ServiceError";
    case MsgKind::kVaultState: return "lamem::wire::VaultState";
    case MsgKind::kHeartbeat: return "lamem::wire::Heartbeat";
    case MsgKind::kMemorySync: return "lamem::wire::MemorySync";
  }
  return "?";
}

const char* ShortTypeName(MsgKind kind) {
  const char* full = WireTypeName(kind);
  return full + sizeof("lamem::wire::") - 1;
}

bool PollUntil(const std::function<bool()>& done, std::chrono::milliseconds timeout) {
  auto deadline = std::chrono::steady_clock::now() + timeout;
  while (!done()) {
    if (std::chrono::steady_clock::now() >= deadline) return false;
    std::this_thread::sleep_for(std::chrono::milliseconds(2));
  }
  return true;
}

void Participant::InvokeGuarded(const RawCallback& cb, void* msg, const std::string& topic) {
  try {
    cb(msg);
  } catch (const std::exception& e) {
    log::Get()->error("event=callback_exception topic={} what=\"{}\"", topic, e.what());
  } catch (...) {
    log::Get()->error("event=callback_exception topic={} what=unknown", topic);
  }
}

std::unique_ptr<Participant> Participant::Create(const Options& options) {
  if (!options.loopback_only && options.security_keystore.empty()) {
    // Said on every participant, at error level: on a shared network anyone
    // can read observations and publish action chunks.
    log::Get()->error(
        "event=insecure_network vendor={} domain={} msg=\"WARNING: multi-host DDS (LAMEM_DDS_NETWORK=any) WITHOUT "
        "security: any host on the network can read every observation and write action chunks the robot executes. "
        "Run with --security <keystore> (LAMEM_DDS_SECURITY), see docs/OPERATIONS.md Security\"",
        VendorName(options.vendor), options.domain_id);
  }
  switch (options.vendor) {
    case Vendor::kFastDds: return CreateFastDdsParticipant(options);
    case Vendor::kCyclone: return CreateCycloneParticipant(options);
  }
  throw TransportError("unknown vendor");
}

}  // namespace lamem::transport

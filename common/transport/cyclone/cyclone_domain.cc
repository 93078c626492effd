#include "common/transport/cyclone/cyclone_domain.h"

#include <sys/socket.h>
#include <sys/un.h>
#include <unistd.h>

#include <cerrno>
#include <cstdlib>
#include <cstring>
#include <fstream>
#include <map>
#include <mutex>

#include <dds/dds.h>

#include "common/log.h"

namespace lamem::transport::cyclone {
namespace {

constexpr uint64_t kSocketBufferBytes = 4u << 20;  // 4 MiB: see notes on large tensors below

// The largest socket buffer the kernel grants (net.core.{r,w}mem_max), or 0
// when it cannot be read (non-Linux).
uint64_t KernelBufferMax(const char* path) {
  std::ifstream f(path);
  uint64_t v = 0;
  return (f >> v) ? v : 0;
}

// Socket buffers. 4 MiB receive buffers are what keeps multi-megabyte
// tensors from stalling in fragment repair. A "min" makes Cyclone refuse to
// start when the kernel grants less, so it is only demanded when
// net.core.rmem_max/wmem_max allow it; otherwise the size is requested
// ("max") and a warning says how to raise the limit.
std::string SocketBufferXml() {
  const uint64_t rmax = KernelBufferMax("/proc/sys/net/core/rmem_max");
  const uint64_t wmax = KernelBufferMax("/proc/sys/net/core/wmem_max");
  if (rmax >= kSocketBufferBytes && wmax >= kSocketBufferBytes) {
    return "<SocketReceiveBufferSize min=\"4MiB\"/>"
           "<SocketSendBufferSize min=\"4MiB\"/>";
  }
  static std::once_flag warned;
  std::call_once(warned, [&] {
    log::Get()->warn(
        "event=cyclone_socket_buffers rmem_max={} wmem_max={} msg=\"kernel caps socket buffers below 4 MiB; "
        "multi-MB tensors may stall. Fix: sysctl -w net.core.rmem_max=4194304 net.core.wmem_max=4194304\"",
        rmax, wmax);
  });
  return "<SocketReceiveBufferSize max=\"4MiB\"/>"
         "<SocketSendBufferSize max=\"4MiB\"/>";
}

struct Entry {
  dds_entity_t handle = 0;
  std::string xml;
  std::string security;
  int refs = 0;
};

std::mutex& RegistryMutex() {
  static std::mutex m;
  return m;
}
std::map<uint32_t, Entry>& Registry() {
  static std::map<uint32_t, Entry> r;
  return r;
}

}  // namespace

std::string RouDiProblem() {
  // iceoryx 2.0 RouDi listens on the unix datagram socket /tmp/roudi. A
  // stale socket file left by a dead RouDi refuses the connect.
  const char* kPath = "/tmp/roudi";
  const std::string how =
      "start the iceoryx daemon first: `iox-roudi &` (Debian package `iceoryx`), or set shared_memory=false "
      "(LAMEM_DDS_SHM=0) to use UDP";
  int fd = ::socket(AF_UNIX, SOCK_DGRAM, 0);
  if (fd < 0) return std::string("cannot create a unix socket: ") + std::strerror(errno);
  sockaddr_un addr{};
  addr.sun_family = AF_UNIX;
  std::strncpy(addr.sun_path, kPath, sizeof(addr.sun_path) - 1);
  int rc = ::connect(fd, reinterpret_cast<sockaddr*>(&addr), sizeof(addr));
  int err = errno;
  ::close(fd);
  if (rc == 0) return "";
  return std::string("no iceoryx RouDi daemon answers on ") + kPath + " (" + std::strerror(err) +
         "); Cyclone with shared memory would abort after ~60 s waiting for it. " + how;
}

size_t IoxMaxSampleBytes() {
  constexpr size_t kHeaderRoom = 1024;  // iceoryx chunk header + Cyclone's iceoryx_header_t, generously
  size_t chunk = 4u << 20;
  if (const char* v = std::getenv("LAMEM_IOX_MAX_CHUNK_BYTES"); v && *v) {
    char* end = nullptr;
    unsigned long long n = std::strtoull(v, &end, 10);
    if (*end != '\0' || n <= kHeaderRoom)
      throw TransportError(std::string("bad LAMEM_IOX_MAX_CHUNK_BYTES '") + v + "' (a byte count above 1024)");
    chunk = static_cast<size_t>(n);
  }
  return chunk - kHeaderRoom;
}

// One domain configuration. Element names are those of Cyclone DDS 0.10
// (docs/manual/options.md of the 0.10 release).
std::string DomainXml(const Options& o) {
  std::string general, discovery, shm;
  if (o.loopback_only) {
    // Discovery and data on 127.0.0.1 only: no multicast (loopback has none
    // anyway), unicast discovery to the well-known ports of participant
    // indices 0..20 on localhost. The default MaxAutoParticipantIndex (9)
    // caps a host at 10 processes per domain; lamem runs more.
    general =
        "<Interfaces><NetworkInterface address=\"127.0.0.1\"/></Interfaces>"
        "<AllowMulticast>false</AllowMulticast>";
    discovery =
        "<ParticipantIndex>auto</ParticipantIndex>"
        "<MaxAutoParticipantIndex>20</MaxAutoParticipantIndex>"
        "<Peers><Peer Address=\"127.0.0.1\"/></Peers>";
  } else {
    // Multi-host: Cyclone picks the best interface and discovers by
    // multicast (its defaults).
    general = "<Interfaces><NetworkInterface autodetermine=\"true\"/></Interfaces>";
  }
  if (o.shared_memory) {
    std::string problem = RouDiProblem();
    if (!problem.empty()) throw TransportError("Cyclone shared memory unavailable: " + problem);
    shm = "<SharedMemory><Enable>true</Enable><LogLevel>warn</LogLevel></SharedMemory>";
  }
  // Large tensors: 64 KB UDP datagrams and fragments cut the per-fragment
  // overhead of a multi-MB sample ~50x versus the 1344 B default.
  general += "<MaxMessageSize>65500B</MaxMessageSize><FragmentSize>65000B</FragmentSize>";
  // Diagnostics only: LAMEM_CYCLONE_TRACE=<file> writes Cyclone's own trace
  // (config, discovery, throttling, ...) there. It changes no behaviour.
  std::string tracing;
  if (const char* t = std::getenv("LAMEM_CYCLONE_TRACE"); t && *t)
    tracing = std::string("<Tracing><Category>config,discovery,throttle,trace</Category><OutputFile>") + t +
              "</OutputFile></Tracing>";
  return "<CycloneDDS><Domain Id=\"any\">"
         "<General>" + general + "</General>"
         "<Discovery>" + discovery + "</Discovery>"
         "<Internal>" + SocketBufferXml() + "</Internal>" +
         shm + tracing +
         "</Domain></CycloneDDS>";
}

std::string SecurityKey(const Options& o) {
  return o.security_keystore.empty() ? "" : o.security_keystore + "|" + o.security_identity;
}

std::unique_ptr<DomainRef> DomainRef::Acquire(uint32_t domain_id, const std::string& xml,
                                              const std::string& security_key) {
  std::lock_guard<std::mutex> lock(RegistryMutex());
  auto& reg = Registry();
  auto it = reg.find(domain_id);
  if (it != reg.end()) {
    if (it->second.security != security_key) {
      auto say = [](const std::string& k) { return k.empty() ? std::string("no security") : "identity " + k; };
      throw TransportError("Cyclone domain " + std::to_string(domain_id) + " already has a participant with " +
                           say(it->second.security) + " in this process; refusing one with " + say(security_key) +
                           ": Cyclone DDS 0.10 would give it the first participant's security settings. Use one "
                           "identity per process and domain");
    }
    if (it->second.xml != xml)
      throw TransportError("Cyclone domain " + std::to_string(domain_id) +
                           " already exists in this process with other network/shared-memory options; "
                           "every participant of one domain in a process must use the same options");
    ++it->second.refs;
    return std::unique_ptr<DomainRef>(new DomainRef(domain_id));
  }
  dds_entity_t h = dds_create_domain(static_cast<dds_domainid_t>(domain_id), xml.c_str());
  if (h == DDS_RETCODE_PRECONDITION_NOT_MET)
    throw TransportError("Cyclone domain " + std::to_string(domain_id) +
                         " was already created in this process outside lamem (e.g. by a plain "
                         "dds_create_participant, configured from CYCLONEDDS_URI); lamem cannot apply its settings");
  if (h < 0)
    throw TransportError("dds_create_domain(" + std::to_string(domain_id) + ") failed: " + dds_strretcode(h) +
                         " (Cyclone's own error lines above say why; config: " + xml + ")");
  reg[domain_id] = Entry{h, xml, security_key, 1};
  log::Get()->debug("event=cyclone_domain_created domain={} config={}", domain_id, xml);
  return std::unique_ptr<DomainRef>(new DomainRef(domain_id));
}

DomainRef::~DomainRef() {
  std::lock_guard<std::mutex> lock(RegistryMutex());
  auto& reg = Registry();
  auto it = reg.find(domain_id_);
  if (it == reg.end() || --it->second.refs > 0) return;
  // Deleting the domain deletes every entity still in it; by now every lamem
  // participant of it has been deleted.
  dds_return_t rc = dds_delete(it->second.handle);
  if (rc < 0) log::Get()->warn("event=cyclone_domain_delete_failed domain={} rc={}", domain_id_, dds_strretcode(rc));
  reg.erase(it);
}

}  // namespace lamem::transport::cyclone

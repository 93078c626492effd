#include "common/transport/fastdds/fastdds_participant_id.h"

#include <arpa/inet.h>
#include <netinet/in.h>
#include <sys/socket.h>
#include <unistd.h>

#include <mutex>
#include <set>
#include <string>

#include "common/transport/transport.h"

namespace lamem::transport::fastdds {

namespace {

std::mutex g_mu;
std::set<int32_t> g_in_use;  // ids leased by this process, guarded by g_mu

// RTPS 2.x well-known ports (spec 9.6.1.1 defaults: PB 7400, DG 250, PG 2,
// d1 10 metatraffic unicast, d3 11 user unicast).
uint32_t MetaUnicastPort(uint32_t domain, int32_t id) { return 7400 + 250 * domain + 10 + 2 * id; }
uint32_t UserUnicastPort(uint32_t domain, int32_t id) { return 7400 + 250 * domain + 11 + 2 * id; }

// True when a UDP socket can bind the port right now, i.e. no participant on
// this host listens there. A racing process may still take it before Fast
// DDS binds; Fast DDS then shifts the port itself, as it would without us.
bool PortFree(uint32_t port, bool loopback_only) {
  if (port > 65535) return false;  // high domains leave room for fewer ids
  int fd = ::socket(AF_INET, SOCK_DGRAM | SOCK_CLOEXEC, 0);
  if (fd < 0) return true;  // cannot probe: let Fast DDS decide
  sockaddr_in a{};
  a.sin_family = AF_INET;
  a.sin_port = htons(static_cast<uint16_t>(port));
  a.sin_addr.s_addr = htonl(loopback_only ? INADDR_LOOPBACK : INADDR_ANY);
  bool ok = ::bind(fd, reinterpret_cast<sockaddr*>(&a), sizeof(a)) == 0;
  ::close(fd);
  return ok;
}

}  // namespace

ParticipantIdLease::ParticipantIdLease(uint32_t domain_id, bool loopback_only) : id_(-1) {
  std::lock_guard<std::mutex> lock(g_mu);
  for (int32_t id = 0; id <= kMaxParticipantId; ++id) {
    if (g_in_use.count(id)) continue;
    if (!PortFree(MetaUnicastPort(domain_id, id), loopback_only)) continue;
    if (!PortFree(UserUnicastPort(domain_id, id), loopback_only)) continue;
    id_ = id;
    g_in_use.insert(id);
    return;
  }
  throw TransportError("fastdds: no free participant id on domain " + std::to_string(domain_id) + " (ids 0.." +
                       std::to_string(kMaxParticipantId) + " all in use)");
}

ParticipantIdLease::~ParticipantIdLease() {
  std::lock_guard<std::mutex> lock(g_mu);
  if (!burned_) g_in_use.erase(id_);
}

}  // namespace lamem::transport::fastdds

// Cyclone DDS domains: lamem's XML configuration and a process-wide,
// refcounted registry of the domains it created.
//
// Cyclone allows dds_create_domain() once per domain id and process, and a
// domain's configuration is fixed at creation, so every lamem participant of
// one domain in a process shares one DomainRef. Asking for the same domain
// with different network settings is an error (TransportError), not a silent
// reuse.
//
// CYCLONEDDS_URI: lamem never reads it. dds_create_domain() with an explicit
// XML configures the domain from that XML alone (the environment variable is
// only consulted when Cyclone creates a domain implicitly), so test isolation
// and loopback-only discovery hold whatever the user's environment says. A
// domain that something else in the process already created implicitly
// (possibly from CYCLONEDDS_URI) is refused with a TransportError.
//
// Security: Cyclone 0.10 gives every participant of a domain in one process
// the security settings of the first one (measured: a second participant
// with another identity got the first one's permissions; a plain participant
// after a secure one fails to be created). So the security identity is part
// of what must match: a participant asking for another identity (or for none,
// or for one where the first had none) on a domain this process already uses
// gets a TransportError instead of silently wrong permissions.
//
// Thread-safe: Acquire() and ~DomainRef() may run on any thread.
#pragma once

#include <cstdint>
#include <memory>
#include <string>

#include "common/transport/transport.h"

namespace lamem::transport::cyclone {

// The <CycloneDDS> XML for these options (see the .cc for every element and
// why). Throws TransportError when shared_memory is requested but cannot work.
std::string DomainXml(const Options& options);
// "keystore|identity", or "" without security.
std::string SecurityKey(const Options& options);

// Holds one reference on a Cyclone domain; the last one deletes it.
class DomainRef {
 public:
  // Creates domain `domain_id` with `xml`, or shares the one lamem already
  // created with the same xml and security identity (SecurityKey()).
  // Throws TransportError otherwise.
  static std::unique_ptr<DomainRef> Acquire(uint32_t domain_id, const std::string& xml,
                                            const std::string& security_key);
  ~DomainRef();
  DomainRef(const DomainRef&) = delete;
  DomainRef& operator=(const DomainRef&) = delete;

  uint32_t domain_id() const { return domain_id_; }

 private:
  explicit DomainRef(uint32_t domain_id) : domain_id_(domain_id) {}
  uint32_t domain_id_;
};

// Why iceoryx shared memory cannot be used right now, or "" when a RouDi
// daemon answers on its well-known socket.
std::string RouDiProblem();

// The largest serialized sample a shared-memory writer may publish: the
// payload size of RouDi's largest mempool chunk (LAMEM_IOX_MAX_CHUNK_BYTES,
// default 4 MiB = iox-roudi's built-in config) less room for the headers.
// iceoryx aborts the whole process when asked for a bigger chunk, so writers
// check this first. Throws TransportError on a malformed variable.
size_t IoxMaxSampleBytes();

}  // namespace lamem::transport::cyclone

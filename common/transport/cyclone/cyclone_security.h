// DDS Security for a Cyclone DDS 0.10 participant: the OMG builtin plugins
// and a lamem keystore's files as participant QoS properties ("dds.sec.*").
//
// Properties rather than the domain XML's <Security> section: Cyclone shares
// one domain (and its XML) among all participants of a process
// (cyclone_domain.h), while each participant may carry its own identity.
// Debian ships the plugins outside the default library path
// (.../libddsc0debian/); the build records where (LAMEM_CYCLONE_SECURITY_DIR),
// and LAMEM_CYCLONE_SECURITY_DIR in the environment overrides it.
// Pure; thread-safe.
#pragma once

#include <dds/dds.h>

#include "common/transport/transport.h"

namespace lamem::transport::cyclone {

// Adds the security properties for o.security_keystore/identity to `qos`;
// throws TransportError when the credentials or plugins are missing.
void AddSecurityQos(const Options& o, dds_qos_t* qos);

}  // namespace lamem::transport::cyclone

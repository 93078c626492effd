// DDS Security credentials of one participant, vendor-neutral (OMG DDS
// Security 1.1 builtin plugins; the backends map these files onto their own
// properties: fastdds_qos.cc, cyclone_security.cc).
//
// A keystore made by `lamem-keys create` holds one CA (identity and
// permissions CA), the signed governance document, and per identity a
// certificate, its private key and its signed permissions document:
//   <keystore>/ca.pem, <keystore>/governance.p7s,
//   <keystore>/identities/<identity>/{cert-<vendor>.pem,key.pem,permissions.p7s}
// and, optionally, <keystore>/permissions_ca.pem: a permissions CA other than
// the identity CA (lamem-keys uses one CA for both).
// Pure functions; thread-safe.
#pragma once

#include <string>

#include "common/transport/transport.h"

namespace lamem::transport {

struct SecurityFiles {
  std::string identity_ca, permissions_ca, governance;  // "file:///abs/path" URIs
  std::string certificate, private_key, permissions;
};

// The credentials for Options::security_keystore / security_identity. Fails
// closed: throws TransportError naming the keystore, the identity and the
// first file that is missing or unreadable, so a service told to be secure
// never starts without them.
SecurityFiles ResolveSecurity(const Options& options);

}  // namespace lamem::transport

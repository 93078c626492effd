#include "common/transport/security.h"

#include <unistd.h>

#include <filesystem>

namespace lamem::transport {

namespace {

std::string Uri(const Options& o, const std::string& path, const std::string& what) {
  std::error_code ec;
  const std::filesystem::path abs = std::filesystem::absolute(path, ec);
  if (ec || !std::filesystem::is_regular_file(abs, ec) || ::access(abs.c_str(), R_OK) != 0)
    throw TransportError("security: cannot read " + what + " " + abs.string() + " (keystore " +
                         o.security_keystore + ", identity '" + o.security_identity +
                         "'); refusing to start without credentials. Make one with `lamem-keys create " +
                         o.security_keystore + "` or `lamem-keys add`");
  // "file://" + absolute path = "file:///abs": Fast DDS wants "file://", Cyclone strips "file:".
  return "file://" + abs.string();
}

}  // namespace

SecurityFiles ResolveSecurity(const Options& o) {
  if (o.security_keystore.empty()) throw TransportError("security: no keystore given");
  std::error_code ec;
  if (!std::filesystem::is_directory(o.security_keystore, ec))
    throw TransportError("security: keystore " + o.security_keystore +
                         " is not a directory; refusing to start without credentials");
  if (o.security_identity.empty())
    throw TransportError("security: keystore " + o.security_keystore + " given but no identity (--identity)");
  const std::string ks = o.security_keystore, id = ks + "/identities/" + o.security_identity;
  SecurityFiles f;
  f.identity_ca = Uri(o, ks + "/ca.pem", "the identity CA");
  // A separate permissions CA when the keystore has one (as SROS2 keystores do).
  std::error_code pec;
  f.permissions_ca = std::filesystem::exists(ks + "/permissions_ca.pem", pec)
                         ? Uri(o, ks + "/permissions_ca.pem", "the permissions CA")
                         : f.identity_ca;
  f.governance = Uri(o, ks + "/governance.p7s", "the governance document");
  // One certificate per vendor: their subjects order the GUIDs so that
  // Cyclone starts every Cyclone <-> Fast DDS handshake (tools/lamem-keys,
  // vendor_cn, says why).
  f.certificate = Uri(o, id + "/cert-" + VendorName(o.vendor) + ".pem", "the identity certificate");
  f.private_key = Uri(o, id + "/key.pem", "the private key");
  f.permissions = Uri(o, id + "/permissions.p7s", "the permissions document");
  return f;
}

}  // namespace lamem::transport

#include "common/transport/cyclone/cyclone_security.h"

#include <unistd.h>

#include <cstdlib>
#include <string>

#include "common/transport/security.h"

#ifndef LAMEM_CYCLONE_SECURITY_DIR
#define LAMEM_CYCLONE_SECURITY_DIR ""
#endif

namespace lamem::transport::cyclone {

namespace {

std::string PluginDir() {
  if (const char* d = std::getenv("LAMEM_CYCLONE_SECURITY_DIR"); d && *d) return d;
  return LAMEM_CYCLONE_SECURITY_DIR;
}

// One plugin library: path, init and finalize symbols (Cyclone's names).
void AddPlugin(dds_qos_t* q, const std::string& dir, const char* prefix, const char* lib, const char* what) {
  const std::string path = dir + "/lib" + lib + ".so";
  if (::access(path.c_str(), R_OK) != 0)
    throw TransportError(std::string("cyclone: security plugin ") + path + " not found (Debian package "
                         "libddsc0debian; set LAMEM_CYCLONE_SECURITY_DIR to its directory); refusing to start");
  const std::string p = std::string("dds.sec.") + prefix + ".library.";
  dds_qset_prop(q, (p + "path").c_str(), path.c_str());
  dds_qset_prop(q, (p + "init").c_str(), (std::string("init_") + what).c_str());
  dds_qset_prop(q, (p + "finalize").c_str(), (std::string("finalize_") + what).c_str());
}

}  // namespace

void AddSecurityQos(const Options& o, dds_qos_t* q) {
  const SecurityFiles f = ResolveSecurity(o);
  const std::string dir = PluginDir();
  AddPlugin(q, dir, "auth", "dds_security_auth", "authentication");
  AddPlugin(q, dir, "access", "dds_security_ac", "access_control");
  AddPlugin(q, dir, "crypto", "dds_security_crypto", "crypto");
  dds_qset_prop(q, "dds.sec.auth.identity_ca", f.identity_ca.c_str());
  dds_qset_prop(q, "dds.sec.auth.identity_certificate", f.certificate.c_str());
  dds_qset_prop(q, "dds.sec.auth.private_key", f.private_key.c_str());
  dds_qset_prop(q, "dds.sec.access.permissions_ca", f.permissions_ca.c_str());
  dds_qset_prop(q, "dds.sec.access.governance", f.governance.c_str());
  dds_qset_prop(q, "dds.sec.access.permissions", f.permissions.c_str());
}

}  // namespace lamem::transport::cyclone

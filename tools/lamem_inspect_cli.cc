#include "tools/lamem_inspect_cli.h"

#include <signal.h>

namespace lamem::inspect {

std::atomic<bool> g_stop{false};

namespace {
void OnSignal(int) { g_stop = true; }
}  // namespace

void InstallStopHandlers() {
  signal(SIGINT, OnSignal);
  signal(SIGTERM, OnSignal);
}

void AddDdsFlags(CLI::App* sub, DdsFlags* f) {
  sub->add_option("--vendor", f->vendor, "DDS vendor of the inspector: fastdds | cyclone (sees both)")
      ->envname("LAMEM_DDS_VENDOR")
      ->capture_default_str()
      ->check(CLI::IsMember({"fastdds", "fast", "fastrtps", "cyclone", "cyclonedds"}));
  sub->add_option("--domain", f->domain, "DDS domain id")->envname("LAMEM_DDS_DOMAIN")->capture_default_str()
      ->check(CLI::Range(0, 232));
  sub->add_flag("--any-network", f->any_network, "discover beyond loopback (multi-host deployments)");
  sub->add_option("--partition", f->partitions, "DDS partition(s) of the endpoints (echo, record)");
  sub->add_option("--security", f->security, "DDS Security keystore made by lamem-keys (empty: plain DDS)")
      ->envname("LAMEM_DDS_SECURITY");
  sub->add_option("--identity", f->identity, "identity in the keystore")->envname("LAMEM_DDS_IDENTITY")
      ->capture_default_str();
}

transport::Options ToOptions(const DdsFlags& f, const std::string& participant_name) {
  transport::Options o;
  o.vendor = transport::ParseVendor(f.vendor);
  o.domain_id = f.domain;
  o.loopback_only = !f.any_network;
  o.partitions = f.partitions;
  o.participant_name = participant_name;
  o.security_keystore = f.security;
  o.security_identity = f.identity;
  return o;
}

}  // namespace lamem::inspect

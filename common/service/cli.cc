#include "common/service/cli.h"

namespace lamem::service {

void CommonFlags::Add(CLI::App& app, bool needs_checkpoint) {
  app.add_option("--vendor", vendor, "DDS vendor: fastdds | cyclone")->envname("LAMEM_DDS_VENDOR");
  app.add_option("--domain", domain, "DDS domain id (0-232)")->envname("LAMEM_DDS_DOMAIN")->check(CLI::Range(0, 232));
  app.add_flag("--shm", shm, "use the vendor's shared-memory transport")->envname("LAMEM_DDS_SHM");
  app.add_flag("--any-network", any_network, "discover peers beyond loopback (multi-host)");
  app.add_option("--security", security, "DDS Security keystore made by lamem-keys (empty: plain DDS)")
      ->envname("LAMEM_DDS_SECURITY");
  app.add_option("--identity", identity, "identity in the keystore (default: this process's role)")
      ->envname("LAMEM_DDS_IDENTITY");
  app.add_option("--log-level", log_level, "trace|debug|info|warn|error")->envname("LAMEM_LOG_LEVEL");
  if (needs_checkpoint) {
    app.add_option("--checkpoint", checkpoint, "checkpoint directory")->envname("LAMEM_CHECKPOINT")->required();
  }
}

void CommonFlags::AddEpisodeBounds(CLI::App& app) {
  app.add_option("--max-open-episodes", max_open_episodes,
                 "episodes this service holds state for at once; one more is answered RESOURCE_EXHAUSTED")
      ->envname("LAMEM_MAX_OPEN_EPISODES")
      ->check(CLI::Range(size_t{1}, size_t{1} << 20));
  app.add_option("--episode-idle-timeout-s", episode_idle_timeout_s,
                 "free an episode's state untouched this long (0: never)")
      ->envname("LAMEM_EPISODE_IDLE_TIMEOUT_S")
      ->check(CLI::Range(0, 1 << 30));
}

transport::Options CommonFlags::TransportOptions(const std::string& participant_name, const std::string& role) const {
  transport::Options o;
  o.vendor = transport::ParseVendor(vendor);
  o.domain_id = domain;
  o.shared_memory = shm;
  o.loopback_only = !any_network;
  if (const char* n = std::getenv("LAMEM_DDS_NETWORK"); n && std::string(n) == "any") o.loopback_only = false;
  o.participant_name = participant_name;
  o.security_keystore = security;
  o.security_identity = identity.empty() ? role : identity;
  return o;
}

}  // namespace lamem::service

// Command-line options every lamem service shares (CLI11): transport
// (--vendor, --domain, --shm, --any-network, --security, --identity; env
// LAMEM_DDS_*), --checkpoint (env LAMEM_CHECKPOINT), --log-level (env
// LAMEM_LOG_LEVEL); for the four pipeline services also --max-open-episodes
// and --episode-idle-timeout-s.
// After parsing, Finish() turns them into transport::Options.
#pragma once

#include <string>

#include <CLI/CLI.hpp>

#include "common/transport/transport.h"

namespace lamem::service {

struct CommonFlags {
  std::string vendor = "cyclone";
  uint32_t domain = 0;
  bool shm = false;
  bool any_network = false;
  std::string security;  // keystore dir (lamem-keys); empty = plain DDS
  std::string identity;  // identity in it; empty = the process's own role
  std::string checkpoint;
  std::string log_level;
  size_t max_open_episodes = 256;  // per-episode state held at once
  int episode_idle_timeout_s = 600;  // free an episode's state untouched this long; 0: never

  void Add(CLI::App& app, bool needs_checkpoint);
  // The pipeline services' --max-open-episodes and --episode-idle-timeout-s.
  void AddEpisodeBounds(CLI::App& app);
  // Throws transport::TransportError on an unknown vendor. `role` is the
  // identity used with --security unless --identity names another
  // ("encoder", "memory", "reasoner", "action_expert", "robot").
  transport::Options TransportOptions(const std::string& participant_name, const std::string& role) const;
};

}  // namespace lamem::service

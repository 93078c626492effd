// lamem-inspect's subcommands and the flags they share.
//
// Each subcommand lives in its own lamem_inspect_<concern>.cc and registers
// itself on the CLI11 app through one Add*Command() function. When the
// subcommand is chosen, its CLI11 callback stores in *run the function main()
// calls after parsing (and after logging is set up); that function returns
// the exit code: 0 success, 1 a runtime failure (DDS, file, store, timeout),
// 2 bad arguments. Not thread-safe (main thread only).
#pragma once

#include <atomic>
#include <cstdint>
#include <functional>
#include <string>
#include <vector>

#include <CLI/CLI.hpp>

#include "common/transport/transport.h"

namespace lamem::inspect {

// --vendor, --domain, --any-network, --partition, --security, --identity
// (environment as in transport::OptionsFromEnv: LAMEM_DDS_VENDOR,
// LAMEM_DDS_DOMAIN, LAMEM_DDS_SECURITY, LAMEM_DDS_IDENTITY). With security
// the identity defaults to "inspect", which may read every lamem topic and
// write none.
struct DdsFlags {
  std::string vendor = "cyclone";
  uint32_t domain = 0;
  bool any_network = false;
  std::vector<std::string> partitions;
  std::string security;
  std::string identity = "inspect";
};
void AddDdsFlags(CLI::App* sub, DdsFlags* flags);
// Throws transport::TransportError on an unknown vendor.
transport::Options ToOptions(const DdsFlags& flags, const std::string& participant_name);

// Set by SIGINT/SIGTERM (installed by InstallStopHandlers); long-running
// subcommands (echo, record) poll it to finish cleanly.
extern std::atomic<bool> g_stop;
void InstallStopHandlers();

using Runner = std::function<int()>;
void AddDiscoveryCommands(CLI::App& app, Runner* run);  // graph, participants, topics
void AddEchoCommand(CLI::App& app, Runner* run);
void AddVaultCommand(CLI::App& app, Runner* run);
void AddRecordCommand(CLI::App& app, Runner* run);
void AddTimelineCommand(CLI::App& app, Runner* run);

}  // namespace lamem::inspect

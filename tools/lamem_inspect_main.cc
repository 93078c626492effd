// lamem-inspect: look into a running lamem deployment and its stored data.
//
//   lamem-inspect graph|participants|topics   who is on the DDS domain (lamem_inspect_discovery.cc)
//   lamem-inspect echo <topic>                print a topic's samples (lamem_inspect_echo.cc)
//   lamem-inspect vault <store.db>            a memory service's stored vaults (lamem_inspect_vault.cc)
//   lamem-inspect record --out trace.jsonl    retrieval traces for timelines (lamem_inspect_record.cc)
//   lamem-inspect timeline <trace.jsonl>      render a retrieval timeline PNG (lamem_inspect_timeline.cc)
//
// Logs go to stderr (warnings and up unless --log-level), results to stdout.
// Exit codes: 0 success, 1 runtime failure (DDS, file, store, timeout), 2 usage,
// 3 `vault` read the store but found damaged episodes (listed with the intact ones).
#include <iostream>

#include <CLI/CLI.hpp>

#include "common/log.h"
#include "tools/lamem_inspect_cli.h"

int main(int argc, char** argv) {
  using namespace lamem;
  CLI::App app{"lamem-inspect: inspect a lamem deployment (DDS graph, topics, vault stores, retrieval timelines)"};
  app.require_subcommand(1);
  std::string level = "warn";
  app.add_option("--log-level", level, "trace|debug|info|warn|error|off")->capture_default_str();
  inspect::Runner run;
  inspect::AddDiscoveryCommands(app, &run);
  inspect::AddEchoCommand(app, &run);
  inspect::AddVaultCommand(app, &run);
  inspect::AddRecordCommand(app, &run);
  inspect::AddTimelineCommand(app, &run);
  try {
    app.parse(argc, argv);
  } catch (const CLI::ParseError& e) {
    return app.exit(e) == 0 ? 0 : 2;  // --help is 0; every usage error is 2
  }
  log::Init("lamem-inspect", level);
  try {
    return run ? run() : 2;
  } catch (const std::exception& e) {  // a bug or an unexpected library failure: say so, never abort
    std::cerr << "lamem-inspect: " << e.what() << "\n";
    return 1;
  }
}

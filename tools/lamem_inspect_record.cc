// `lamem-inspect record --out trace.jsonl`: subscribes to MemoryTokens and
// VaultState and writes each step's RetrievalTrace and each vault state as
// JSON lines (format in lamem_inspect_timeline.h), the input of `timeline`.
// VaultState is transient-local, so a recorder started mid-episode still
// learns the step ranges of every unit the vaults hold when it joins.
// Lines are written and flushed on the main thread as they arrive, so a
// recorder that is killed keeps everything up to its last line.
#include <chrono>
#include <fstream>
#include <iostream>

#include "common/transport/topics.h"
#include "tools/lamem_inspect_cli.h"
#include "tools/lamem_inspect_queue.h"
#include "tools/lamem_inspect_timeline.h"

namespace lamem::inspect {
namespace {

struct Args {
  DdsFlags dds;
  std::string out;
  int64_t episode = 0;
  bool have_episode = false;
  int64_t count = 0;
  double timeout_s = 0;
};

int RunRecord(const Args& a) {
  std::ofstream file(a.out, std::ios::trunc);
  if (!file) {
    std::cerr << "lamem-inspect: cannot write " << a.out << "\n";
    return 1;
  }
  file << TraceHeaderJson().dump() << "\n" << std::flush;

  WorkQueue queue;
  int64_t steps = 0, states = 0;
  auto wanted = [&a](int64_t ep) { return !a.have_episode || ep == a.episode; };
  std::unique_ptr<transport::Participant> participant;
  std::unique_ptr<transport::Reader<msg::MemoryTokens>> tokens;
  std::unique_ptr<transport::Reader<msg::VaultState>> vaults;
  try {
    participant = transport::Participant::Create(ToOptions(a.dds, "lamem-inspect-record"));
    // Vault states first: their transient-local history arrives at once.
    vaults = participant->CreateReader<msg::VaultState>(
        topics::kVaultState.name, topics::kVaultState.qos, [&](msg::VaultState&& v) {
          if (!wanted(v.episode_id)) return;
          auto line = std::make_shared<std::string>(TraceLineJson(v).dump());
          queue.Post([&, line] {
            file << *line << "\n" << std::flush;
            ++states;
          });
        });
    tokens = participant->CreateReader<msg::MemoryTokens>(
        topics::kMemoryTokens.name, topics::kMemoryTokens.qos, [&](msg::MemoryTokens&& m) {
          if (!wanted(m.episode_id)) return;
          auto line = std::make_shared<std::string>(TraceLineJson(m).dump());
          queue.Post([&, line] {
            file << *line << "\n" << std::flush;
            ++steps;
          });
        });
  } catch (const std::exception& e) {
    std::cerr << "lamem-inspect: " << e.what() << "\n";
    return 1;
  }
  std::cerr << "lamem-inspect: recording " << topics::kMemoryTokens.name << " and " << topics::kVaultState.name
            << " to " << a.out << " (Ctrl-C to stop)\n";

  InstallStopHandlers();
  const auto start = std::chrono::steady_clock::now();
  bool timed_out = false;
  while (!g_stop && (a.count == 0 || steps < a.count)) {
    if (a.timeout_s > 0 && std::chrono::steady_clock::now() - start > std::chrono::duration<double>(a.timeout_s)) {
      timed_out = true;
      break;
    }
    queue.Drain(std::chrono::milliseconds(50), [] { return true; });
  }
  tokens.reset();
  vaults.reset();
  participant.reset();
  queue.Drain(std::chrono::milliseconds(0), [] { return true; });  // what arrived before the readers went
  std::cerr << "lamem-inspect: recorded " << steps << " step trace(s) and " << states << " vault state(s) to "
            << a.out << "\n";
  if (!file) {
    std::cerr << "lamem-inspect: write error on " << a.out << "\n";
    return 1;
  }
  return timed_out && a.count > 0 && steps < a.count ? 1 : 0;
}

}  // namespace

void AddRecordCommand(CLI::App& app, Runner* run) {
  auto a = std::make_shared<Args>();
  CLI::App* sub = app.add_subcommand("record", "record retrieval traces (MemoryTokens + VaultState) as JSON lines");
  sub->add_option("--out", a->out, "trace file to write (replaced)")->required();
  AddDdsFlags(sub, &a->dds);
  auto* ep = sub->add_option("--episode", a->episode, "only this episode");
  sub->add_option("--count", a->count, "stop after N step traces (0 = until Ctrl-C)")->check(CLI::NonNegativeNumber);
  sub->add_option("--timeout-s", a->timeout_s, "stop after this long (exit 1 if --count was not reached)")
      ->check(CLI::NonNegativeNumber);
  sub->callback([run, a, ep] {
    a->have_episode = ep->count() > 0;
    *run = [a] { return RunRecord(*a); };
  });
}

}  // namespace lamem::inspect

// lamem-bench-store: what the vault store's integrity costs per control step.
// Runs the memory service's per-step store work (SaveReply, then SaveEpisode
// with one new unit in each vault, merges past capacity) at the given sizes,
// and, side by side in the same run, the two parts this store adds to it:
// CRC32C over the same record bytes and the commit log's two appends.
// Usage: lamem-bench-store [--steps 400] [--dim 256] [--rows 4] [--capacity 16] [--dir /tmp]
// Not a test: prints microseconds per step (mean over the last half: vaults full).
#include <unistd.h>

#include <chrono>
#include <cstdio>
#include <filesystem>
#include <random>
#include <string>
#include <vector>

#include <CLI/CLI.hpp>

#include "common/crc32c.h"
#include "services/memory/commit_log.h"
#include "services/memory/vault_store.h"

using namespace lamem;
using Clock = std::chrono::steady_clock;

int main(int argc, char** argv) {
  CLI::App app{"lamem-bench-store: per-step cost of the vault store, its checksums and its commit log"};
  int steps = 400;
  uint32_t dim = 256, rows = 4, capacity = 16;
  std::string dir = "/tmp";
  app.add_option("--steps", steps)->check(CLI::Range(2, 100000));
  app.add_option("--dim", dim, "C, the hidden size")->check(CLI::Range(1, 8192));
  app.add_option("--rows", rows, "rows of a unit (N_s = N_a at the tiny checkpoint: 4)")->check(CLI::Range(1, 256));
  app.add_option("--capacity", capacity, "vault capacity")->check(CLI::Range(1, 4096));
  app.add_option("--dir", dir, "where the temporary store goes");
  CLI11_PARSE(app, argc, argv);

  const std::string tmp = dir + "/lamem-bench-store-" + std::to_string(::getpid());
  std::filesystem::create_directories(tmp);
  std::unique_ptr<memory::VaultStore> store;
  if (Status s = memory::VaultStore::Open(tmp + "/vaults.db", false, &store); !s.ok()) {
    std::fprintf(stderr, "%s\n", s.ToString().c_str());
    return 1;
  }
  memory::CommitLog log;
  if (Status s = log.Open(tmp + "/alone.commits", false, false); !s.ok()) {
    std::fprintf(stderr, "%s\n", s.ToString().c_str());
    return 1;
  }
  std::mt19937 rng(7);
  std::normal_distribution<float> g(0.f, 1.f);
  memory::Vault sv(capacity, rows, dim), lv(capacity, rows, dim);
  std::vector<float> unit(size_t{rows} * dim);
  msg::MemoryTokens m;
  m.episode_id = 1;
  m.memory_short = Tensor::Zeros(DType::kF32, {2 * rows, dim});
  m.memory_long = Tensor::Zeros(DType::kF32, {rows, dim});
  const Tensor short_unit = Tensor::Zeros(DType::kF32, {rows, dim});
  // The bytes one step checksums: the reply (two readouts + the unit), two new unit records, the header.
  std::vector<uint8_t> record_bytes((3 * rows + 2 * rows + 2 * rows) * size_t{dim} * 4 + 2 * dim * 4 + 256);
  for (auto& b : record_bytes) b = static_cast<uint8_t>(rng());

  double store_us = 0, crc_us = 0, table_us = 0, log_us = 0;
  int measured = 0;
  uint32_t sink = 0;
  for (int t = 0; t < steps; ++t) {
    for (auto& v : unit) v = g(rng);
    if (!sv.AppendMeanKey(t, unit.data()).ok() || !lv.AppendMeanKey(t, unit.data()).ok()) return 1;
    memory::StoredEpisode e;
    e.episode_id = 1;
    e.open = true;
    e.last_written_step = t;
    e.short_vault = sv.Export();
    e.long_vault = lv.Export();
    m.step = t;
    const auto t0 = Clock::now();
    if (Status s = store->SaveReply(m, short_unit); !s.ok()) return 1;
    if (Status s = store->SaveEpisode(e); !s.ok()) return 1;
    const auto t1 = Clock::now();
    sink += Crc32c(record_bytes.data(), record_bytes.size());
    const auto t2 = Clock::now();
    if (!log.RecordReply(2, t).ok() || !log.RecordSave(2, t, true).ok()) return 1;
    const auto t3 = Clock::now();
    sink += Crc32cPortable(record_bytes.data(), record_bytes.size());
    const auto t4 = Clock::now();
    if (t >= steps / 2) {
      store_us += std::chrono::duration<double, std::micro>(t1 - t0).count();
      crc_us += std::chrono::duration<double, std::micro>(t2 - t1).count();
      log_us += std::chrono::duration<double, std::micro>(t3 - t2).count();
      table_us += std::chrono::duration<double, std::micro>(t4 - t3).count();
      ++measured;
    }
  }
  store.reset();
  std::filesystem::remove_all(tmp);
  std::printf("store step (SaveReply + SaveEpisode, checksums and commit log included): %8.1f us\n",
              store_us / measured);
  std::printf("  of which CRC32C over the step's %zu record bytes:                  %8.1f us (%.0f MB/s)\n",
              record_bytes.size(), crc_us / measured,
              record_bytes.size() / (crc_us / measured));
  std::printf("  (the same bytes, table-driven CRC32C, not used when SSE4.2 is there: %8.1f us)\n",
              table_us / measured);
  std::printf("  of which the commit log's two appends:                             %8.1f us\n", log_us / measured);
  std::printf("(dim %u, rows %u, capacity %u, %d steps, mean of the last %d; checksum %08x)\n", dim, rows, capacity,
              steps, measured, sink);
  return 0;
}

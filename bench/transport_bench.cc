// lamem-bench-transport: round-trip latency and throughput of the transport.
//
// For each pairing (this process's vendor -> a lamem-echo child's vendor),
// each path (UDP loopback, vendor shared memory where the pairing has one) and
// each payload size, it ping-pongs ActionTokens tensors and reports p50/p99
// round trip, the implied one-way latency (RTT/2), burst throughput, and
// memcpy of the same size measured in the same run for scale.
// With --security KEYSTORE every case runs twice, plain then with DDS
// Security on (both sides the keystore's "bench" identity; lamem/bench/*
// topics are encrypted and signed like the pipeline's data topics).
//
//   lamem-bench-transport [--sizes 4096,262144,1048576,8388608] [--iters 200] [--security KEYSTORE]
#include <algorithm>
#include <condition_variable>
#include <mutex>
#include <chrono>
#include <cstdio>
#include <cstring>
#include <string>
#include <vector>

#include <CLI/CLI.hpp>

#include "common/log.h"
#include "common/subprocess.h"
#include "common/transport/transport.h"

namespace {

using namespace lamem;
using Clock = std::chrono::steady_clock;

double Percentile(std::vector<double> v, double p) {
  if (v.empty()) return 0;
  std::sort(v.begin(), v.end());
  return v[std::min(v.size() - 1, static_cast<size_t>(p * (v.size() - 1) + 0.5))];
}

double MemcpyUs(size_t bytes, int iters) {
  std::vector<uint8_t> a(bytes, 1), b(bytes, 0);
  std::vector<double> t;
  for (int i = 0; i < iters; ++i) {
    auto t0 = Clock::now();
    std::memcpy(b.data(), a.data(), bytes);
    asm volatile("" : : "r"(b.data()) : "memory");
    t.push_back(std::chrono::duration<double, std::micro>(Clock::now() - t0).count());
    a[i % bytes] = static_cast<uint8_t>(i);
  }
  return Percentile(t, 0.5);
}

struct Result {
  double p50_us = 0, p99_us = 0, burst_mb_s = 0;
  int lost = 0;
};

// One pairing/path/size. Each ping carries a sequence number in `step`; the
// echo returns it unchanged, so a late reply to a timed-out ping is ignored.
Result Run(transport::Participant& p, const std::string& prefix, size_t bytes, int iters) {
  std::mutex mu;
  std::condition_variable cv;
  int32_t last_seen = -1;
  int received = 0;
  auto w = p.CreateWriter<msg::ActionTokens>(prefix + "/in/ActionTokens", transport::Qos::kStream);
  auto r = p.CreateReader<msg::ActionTokens>(prefix + "/out/ActionTokens", transport::Qos::kStream,
                                             [&](msg::ActionTokens&& m) {
                                               std::lock_guard<std::mutex> lock(mu);
                                               last_seen = std::max(last_seen, m.step);
                                               ++received;
                                               cv.notify_all();
                                             });
  Result res;
  if (!w->WaitForReaders(1, std::chrono::seconds(10)) || !r->WaitForWriters(1, std::chrono::seconds(10))) {
    res.lost = iters;
    return res;
  }
  msg::ActionTokens m;
  m.episode_id = 1;
  m.action_tokens = Tensor::Zeros(DType::kF32, {static_cast<uint32_t>(bytes / 4)});
  auto ping = [&](int32_t seq, std::chrono::milliseconds timeout) {
    m.step = seq;
    w->Write(m);
    std::unique_lock<std::mutex> lock(mu);
    return cv.wait_for(lock, timeout, [&] { return last_seen >= seq; });
  };
  // Warm-up: also absorbs the loss of the first samples after matching.
  int32_t seq = 0;
  for (int i = 0; i < 20; ++i) ping(++seq, std::chrono::milliseconds(500));
  std::vector<double> rtt;
  for (int i = 0; i < iters; ++i) {
    auto t0 = Clock::now();
    if (ping(++seq, std::chrono::seconds(2))) {
      rtt.push_back(std::chrono::duration<double, std::micro>(Clock::now() - t0).count());
    } else {
      ++res.lost;
    }
  }
  res.p50_us = Percentile(rtt, 0.5);
  res.p99_us = Percentile(rtt, 0.99);
  // Burst: keep up to 4 pings in flight (the stream QoS keeps 16), count replies.
  const int burst = std::max(8, std::min(200, static_cast<int>((64u << 20) / std::max<size_t>(bytes, 1))));
  {
    std::unique_lock<std::mutex> lock(mu);
    received = 0;
  }
  const int32_t first = seq + 1;
  auto t0 = Clock::now();
  for (int i = 0; i < burst; ++i) {
    {
      std::unique_lock<std::mutex> lock(mu);
      cv.wait_for(lock, std::chrono::seconds(2), [&] { return last_seen >= seq - 3; });
    }
    m.step = ++seq;
    w->Write(m);
  }
  {
    std::unique_lock<std::mutex> lock(mu);
    cv.wait_for(lock, std::chrono::seconds(10), [&] { return last_seen >= seq; });
  }
  double secs = std::chrono::duration<double>(Clock::now() - t0).count();
  (void)first;
  res.burst_mb_s = static_cast<double>(bytes) * burst / secs / 1e6;
  return res;
}

}  // namespace

int main(int argc, char** argv) {
  CLI::App app{"lamem transport benchmark"};
  std::vector<size_t> sizes = {4096, 262144, 1048576, 8388608};
  int iters = 200;
  uint32_t domain = 77;
  app.add_option("--sizes", sizes, "payload sizes in bytes")->delimiter(',');
  app.add_option("--iters", iters, "timed round trips per case");
  app.add_option("--domain", domain, "DDS domain id");
  std::string keystore, only;
  app.add_option("--only", only, "run one pairing only, e.g. fastdds-cyclone or fastdds-fastdds-shm");
  app.add_option("--security", keystore, "also run every case with DDS Security (lamem-keys keystore)");
  CLI11_PARSE(app, argc, argv);
  log::Init("bench", "warn");

  struct Case {
    transport::Vendor a, b;
    bool shm;
    bool secure = false;
  };
  using V = transport::Vendor;
  std::vector<Case> cases = {{V::kCyclone, V::kCyclone, false}, {V::kFastDds, V::kFastDds, false},
                             {V::kFastDds, V::kFastDds, true},  {V::kFastDds, V::kCyclone, false},
                             {V::kCyclone, V::kFastDds, false}};
  if (!keystore.empty()) {
    std::vector<Case> both;
    for (Case c : cases) {
      both.push_back(c);
      c.secure = true;
      both.push_back(c);
    }
    cases = both;
  }
  const std::string bin = BinDir();
  std::printf("%-22s %-5s %-6s %10s %10s %10s %11s %10s %6s %10s\n", "pairing", "path", "sec", "bytes", "rtt_p50_us",
              "rtt_p99_us", "oneway_us", "MB/s", "lost", "memcpy_us");
  for (const auto& c : cases) {
    const std::string name = std::string(transport::VendorName(c.a)) + "-" + transport::VendorName(c.b) +
                             (c.shm ? "-shm" : "");
    if (!only.empty() && name != only) continue;
    // Cyclone accepts only [A-Za-z0-9_/] in topic names.
    std::string prefix = std::string("lamem/bench/") + transport::VendorName(c.a) + "_" + transport::VendorName(c.b) +
                         (c.shm ? "_shm" : "") + (c.secure ? "_sec" : "");
    std::vector<std::string> argv_echo = {bin + "/lamem-echo", "--vendor", transport::VendorName(c.b), "--domain",
                                          std::to_string(domain), "--in", prefix + "/in", "--out", prefix + "/out",
                                          "--stdin-exit", "--log-level", "warn"};
    if (c.shm) argv_echo.push_back("--shm");
    if (c.secure) argv_echo.insert(argv_echo.end(), {"--security", keystore, "--identity", "bench"});
    ChildProcess echo(argv_echo, "/tmp/lamem-bench-echo.log");
    if (!echo.WaitForLine("READY", std::chrono::seconds(20))) {
      std::fprintf(stderr, "echo did not start: %s\n", echo.ReadLog().c_str());
      continue;
    }
    transport::Options o;
    o.vendor = c.a;
    o.domain_id = domain;
    o.shared_memory = c.shm;
    if (c.secure) {
      o.security_keystore = keystore;
      o.security_identity = "bench";
    }
    auto p = transport::Participant::Create(o);
    for (size_t bytes : sizes) {
      Result r = Run(*p, prefix, bytes, iters);
      std::string pairing = std::string(transport::VendorName(c.a)) + "->" + transport::VendorName(c.b);
      std::printf("%-22s %-5s %-6s %10zu %10.1f %10.1f %11.1f %10.1f %6d %10.1f\n", pairing.c_str(),
                  c.shm ? "shm" : "udp", c.secure ? "secure" : "plain", bytes, r.p50_us, r.p99_us, r.p50_us / 2, r.burst_mb_s, r.lost,
                  MemcpyUs(bytes, 50));
      std::fflush(stdout);
    }
  }
  return 0;
}

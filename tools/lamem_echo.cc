// lamem-echo: republishes every lamem message type it receives.
//
// For each type it reads <in>/<Type> and writes the same sample, unchanged,
// to <out>/<Type>. It is the far end of the cross-process and cross-vendor
// tests and of the transport benchmark; operators use it to check that two
// hosts or two vendors see each other. Prints "READY" once every endpoint
// exists; exits on SIGTERM/SIGINT or when stdin closes (with --stdin-exit).
#include <signal.h>
#include <unistd.h>

#include <atomic>
#include <condition_variable>
#include <deque>
#include <functional>
#include <iostream>
#include <mutex>
#include <thread>
#include <vector>

#include <CLI/CLI.hpp>

#include "common/log.h"
#include "common/transport/message_types.h"
#include "common/transport/transport.h"

namespace {
std::atomic<bool> g_stop{false};
void OnSignal(int) { g_stop = true; }
}  // namespace

int main(int argc, char** argv) {
  using namespace lamem;
  CLI::App app{"lamem-echo: republish every lamem message type"};
  std::string vendor = "cyclone", in = "lamem/echo/in", out = "lamem/echo/out", qos_name = "stream", level;
  uint32_t domain = 0;
  bool shm = false, any_network = false, stdin_exit = false;
  app.add_option("--vendor", vendor, "fastdds | cyclone")->envname("LAMEM_DDS_VENDOR");
  app.add_option("--domain", domain, "DDS domain id")->envname("LAMEM_DDS_DOMAIN");
  app.add_option("--in", in, "input topic prefix");
  app.add_option("--out", out, "output topic prefix");
  app.add_option("--qos", qos_name, "stream | state | control");
  app.add_flag("--shm", shm, "use the vendor's shared-memory transport");
  app.add_flag("--any-network", any_network, "discover beyond loopback");
  std::string security, identity = "bench";
  app.add_option("--security", security, "DDS Security keystore (lamem-keys)")->envname("LAMEM_DDS_SECURITY");
  app.add_option("--identity", identity, "identity in the keystore")->envname("LAMEM_DDS_IDENTITY");
  app.add_flag("--stdin-exit", stdin_exit, "exit when stdin reaches EOF (tests)");
  app.add_option("--log-level", level, "trace|debug|info|warn|error");
  CLI11_PARSE(app, argc, argv);
  log::Init("lamem-echo", level);

  transport::Options opts;
  try {
    opts.vendor = transport::ParseVendor(vendor);
  } catch (const std::exception& e) {
    std::cerr << e.what() << "\n";
    return 2;
  }
  opts.domain_id = domain;
  opts.shared_memory = shm;
  opts.loopback_only = !any_network;
  opts.participant_name = "lamem-echo";
  opts.security_keystore = security;
  opts.security_identity = identity;
  const transport::Qos qos = qos_name == "state"     ? transport::Qos::kState
                             : qos_name == "control" ? transport::Qos::kControl
                                                     : transport::Qos::kStream;

  // Writes happen on one worker thread, never inside a DDS callback.
  std::mutex mu;
  std::condition_variable cv;
  std::deque<std::function<void()>> work;
  auto post = [&](std::function<void()> f) {
    { std::lock_guard<std::mutex> lock(mu); work.push_back(std::move(f)); }
    cv.notify_one();
  };

  std::unique_ptr<transport::Participant> participant;
  std::vector<std::shared_ptr<void>> endpoints;
  try {
    participant = transport::Participant::Create(opts);
    transport::ForEachMessageType([&](auto tag) {
      using T = typename decltype(tag)::type;
      const std::string name = transport::ShortTypeName(transport::KindOf<T>::value);
      std::shared_ptr<transport::Writer<T>> w = participant->CreateWriter<T>(out + "/" + name, qos);
      auto r = participant->CreateReader<T>(in + "/" + name, qos, [w, &post](T&& m) {
        auto shared = std::make_shared<T>(std::move(m));
        post([w, shared] { w->Write(*shared); });
      });
      endpoints.push_back(w);
      endpoints.push_back(std::shared_ptr<transport::Reader<T>>(std::move(r)));
    });
  } catch (const std::exception& e) {
    log::Get()->error("event=startup_failed what=\"{}\"", e.what());
    return 1;
  }

  signal(SIGTERM, OnSignal);
  signal(SIGINT, OnSignal);
  if (stdin_exit) {
    std::thread([] {
      char buf[64];
      while (::read(0, buf, sizeof buf) > 0) {
      }
      g_stop = true;
    }).detach();
  }
  log::Get()->info("event=ready vendor={} domain={} in={} out={}", vendor, domain, in, out);
  std::cout << "READY" << std::endl;

  while (!g_stop) {
    std::unique_lock<std::mutex> lock(mu);
    cv.wait_for(lock, std::chrono::milliseconds(50), [&] { return !work.empty(); });
    while (!work.empty()) {
      auto f = std::move(work.front());
      work.pop_front();
      lock.unlock();
      f();
      lock.lock();
    }
  }
  // Readers first, so no callback posts into a queue nobody drains.
  endpoints.clear();
  participant.reset();
  return 0;
}

// `lamem-inspect echo <topic>`: prints every sample of one topic, one line
// each (lamem_inspect_format.h), or one JSON object per line with --json.
//
// The type comes from the topic table (common/transport/topics.h), --type,
// or else from discovery: the type name a live writer announces. Samples are
// formatted and printed on the main thread; the reader callback only queues
// them, so a slow terminal never stalls the DDS thread.
#include <chrono>
#include <iostream>
#include <thread>

#include "common/transport/discovery.h"
#include "common/transport/message_types.h"
#include "tools/lamem_inspect_cli.h"
#include "tools/lamem_inspect_format.h"
#include "tools/lamem_inspect_queue.h"

namespace lamem::inspect {
namespace {

struct Args {
  DdsFlags dds;
  std::string topic;
  std::string type;
  std::string qos;
  int64_t count = 0;
  double timeout_s = 0;
  int wait_ms = 2000;
  bool json = false;
  bool full = false;
};

bool ParseQos(const std::string& s, transport::Qos* q) {
  if (s == "stream") *q = transport::Qos::kStream;
  else if (s == "state") *q = transport::Qos::kState;
  else if (s == "control") *q = transport::Qos::kControl;
  else return false;
  return true;
}

// The type of `topic` as a live writer announces it, waiting up to wait_ms.
bool DiscoverType(const Args& a, transport::MsgKind* kind, transport::Qos* qos, std::string* error) {
  auto mon = transport::DiscoveryMonitor::Create(ToOptions(a.dds, "lamem-inspect-discovery"));
  const auto deadline = std::chrono::steady_clock::now() + std::chrono::milliseconds(a.wait_ms);
  do {
    for (const auto& e : mon->Snapshot().endpoints) {
      if (e.topic != a.topic || !e.is_writer) continue;
      if (!ParseKind(e.type, kind)) {
        *error = "topic '" + a.topic + "' carries type '" + e.type + "', which is not a lamem message type";
        return false;
      }
      // A reader may ask for no more durability than the writer offers.
      *qos = e.transient_local ? transport::Qos::kControl : transport::Qos::kStream;
      return true;
    }
    std::this_thread::sleep_for(std::chrono::milliseconds(50));
  } while (std::chrono::steady_clock::now() < deadline && !g_stop);
  *error = "topic '" + a.topic + "' is not in the lamem topic table and no writer of it was discovered within " +
           std::to_string(a.wait_ms) + " ms; give its type with --type";
  return false;
}

int RunEcho(const Args& a) {
  transport::MsgKind kind{};
  transport::Qos qos = transport::Qos::kStream;
  if (!a.type.empty()) {
    if (!ParseKind(a.type, &kind)) {
      std::cerr << "lamem-inspect: unknown message type '" << a.type << "' (e.g. MemoryTokens)\n";
      return 2;
    }
    transport::MsgKind table_kind;
    KindOfTopic(a.topic, &table_kind, &qos);  // the table's QoS when the topic is known
  } else if (!KindOfTopic(a.topic, &kind, &qos)) {
    std::string error;
    try {
      if (!DiscoverType(a, &kind, &qos, &error)) {
        std::cerr << "lamem-inspect: " << error << "\n";
        return 1;
      }
    } catch (const std::exception& e) {
      std::cerr << "lamem-inspect: " << e.what() << "\n";
      return 1;
    }
  }
  if (!a.qos.empty() && !ParseQos(a.qos, &qos)) {
    std::cerr << "lamem-inspect: --qos must be stream, state or control\n";
    return 2;
  }

  WorkQueue queue;
  int64_t printed = 0;
  std::unique_ptr<transport::Participant> participant;
  std::shared_ptr<void> reader;
  try {
    participant = transport::Participant::Create(ToOptions(a.dds, "lamem-inspect"));
    transport::ForEachMessageType([&](auto tag) {
      using T = typename decltype(tag)::type;
      if (transport::KindOf<T>::value != kind) return;
      const bool json = a.json, full = a.full;
      auto r = participant->CreateReader<T>(a.topic, qos, [&queue, &printed, json, full](T&& m) {
        auto shared = std::make_shared<T>(std::move(m));
        queue.Post([shared, json, full, &printed] {
          std::cout << (json ? ToJson(*shared, full).dump() : FormatLine(*shared)) << std::endl;
          ++printed;
        });
      });
      reader = std::shared_ptr<transport::Reader<T>>(std::move(r));
    });
  } catch (const std::exception& e) {
    std::cerr << "lamem-inspect: " << e.what() << "\n";
    return 1;
  }
  std::cerr << "lamem-inspect: echo " << a.topic << " (" << transport::WireTypeName(kind) << ") on "
            << a.dds.vendor << " domain " << a.dds.domain << "\n";

  InstallStopHandlers();
  const auto start = std::chrono::steady_clock::now();
  bool timed_out = false;
  while (!g_stop && (a.count == 0 || printed < a.count)) {
    if (a.timeout_s > 0 && std::chrono::steady_clock::now() - start > std::chrono::duration<double>(a.timeout_s)) {
      timed_out = true;
      break;
    }
    queue.Drain(std::chrono::milliseconds(50), [&] { return a.count == 0 || printed < a.count; });
  }
  reader.reset();  // no callback after this, so `queue` may go
  participant.reset();
  if (timed_out && a.count > 0) {
    std::cerr << "lamem-inspect: timed out after " << a.timeout_s << " s with " << printed << " of " << a.count
              << " samples\n";
    return 1;
  }
  return 0;
}

}  // namespace

void AddEchoCommand(CLI::App& app, Runner* run) {
  auto a = std::make_shared<Args>();
  CLI::App* sub = app.add_subcommand("echo", "print each sample of a lamem topic (tensors summarised)");
  sub->add_option("topic", a->topic, "topic name, e.g. lamem/memory_tokens")->required();
  AddDdsFlags(sub, &a->dds);
  sub->add_option("--type", a->type, "message type (MemoryTokens, ...) for topics outside the lamem table");
  sub->add_option("--qos", a->qos, "reader QoS: stream | state | control (default: the topic's)");
  sub->add_option("--count", a->count, "exit after N samples (0 = until Ctrl-C)")->check(CLI::NonNegativeNumber);
  sub->add_option("--timeout-s", a->timeout_s, "give up after this long (exit 1 if --count was not reached)")
      ->check(CLI::NonNegativeNumber);
  sub->add_option("--wait-ms", a->wait_ms, "how long to look for a writer when the type must be discovered")
      ->capture_default_str();
  sub->add_flag("--json", a->json, "one JSON object per sample");
  sub->add_flag("--full", a->full, "with --json: every tensor element (and the image bytes, base64)");
  sub->callback([run, a] { *run = [a] { return RunEcho(*a); }; });
}

}  // namespace lamem::inspect

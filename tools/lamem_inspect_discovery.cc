// `lamem-inspect graph|participants|topics`: the live DDS graph from the
// built-in discovery topics (common/transport/discovery.h).
#include "tools/lamem_inspect_discovery.h"

#include <algorithm>
#include <chrono>
#include <iostream>
#include <map>
#include <set>
#include <sstream>
#include <thread>

#include "tools/lamem_inspect_cli.h"

namespace lamem::inspect {
namespace {

using transport::DiscoveredEndpoint;
using transport::DiscoveredParticipant;
using transport::DiscoverySnapshot;

// Column-aligned rows (two spaces between columns).
std::string Table(const std::vector<std::vector<std::string>>& rows) {
  std::vector<size_t> width;
  for (const auto& r : rows)
    for (size_t i = 0; i < r.size(); ++i) {
      if (width.size() <= i) width.push_back(0);
      width[i] = std::max(width[i], r[i].size());
    }
  std::string out;
  for (const auto& r : rows) {
    std::string line;
    for (size_t i = 0; i < r.size(); ++i) {
      line += r[i];
      if (i + 1 < r.size()) line += std::string(width[i] - r[i].size() + 2, ' ');
    }
    out += line + "\n";
  }
  return out;
}

std::string Join(const std::set<std::string>& s, const char* sep = ",") {
  std::string out;
  for (const auto& x : s) out += (out.empty() ? "" : sep) + x;
  return out.empty() ? "-" : out;
}

// Participant prefix -> a short label: its name, or its prefix when unnamed.
std::map<std::string, std::string> Labels(const DiscoverySnapshot& s) {
  std::map<std::string, std::string> m;
  for (const auto& p : s.participants) m[p.guid_prefix] = p.name.empty() ? p.guid_prefix : p.name;
  return m;
}

std::string QosText(const DiscoveredEndpoint& e) {
  std::string q = std::string(e.reliable ? "reliable" : "best-effort") + " " +
                  (e.transient_local ? "transient-local" : "volatile");
  if (!e.partitions.empty()) {
    q += " partitions=";
    for (size_t i = 0; i < e.partitions.size(); ++i) q += (i ? "," : "") + e.partitions[i];
  }
  return q;
}

// Endpoints grouped by topic, in snapshot order (writers first).
std::map<std::string, std::vector<const DiscoveredEndpoint*>> ByTopic(const DiscoverySnapshot& s) {
  std::map<std::string, std::vector<const DiscoveredEndpoint*>> m;
  for (const auto& e : s.endpoints) m[e.topic].push_back(&e);
  return m;
}

int RunDiscovery(const std::string& what, const DdsFlags& flags, int wait_ms, bool json, bool include_self) {
  std::unique_ptr<transport::DiscoveryMonitor> mon;
  try {
    mon = transport::DiscoveryMonitor::Create(ToOptions(flags, "lamem-inspect"));
  } catch (const std::exception& e) {
    std::cerr << "lamem-inspect: " << e.what() << "\n";
    return 1;
  }
  // Discovery is asynchronous; a fixed wait is what makes the answer complete
  // (Fast DDS announces every 1 s, both vendors answer new peers at once).
  std::this_thread::sleep_for(std::chrono::milliseconds(wait_ms));
  DiscoverySnapshot s = mon->Snapshot();
  if (!include_self) s = WithoutSelf(s);
  if (json) {
    Json j = SnapshotJson(s);
    if (what == "participants") j = j["participants"];
    else if (what == "topics") j = j["topics"];
    std::cout << j.dump(2) << "\n";
  } else if (what == "participants") {
    std::cout << FormatParticipants(s);
  } else if (what == "topics") {
    std::cout << FormatTopics(s);
  } else {
    std::cout << FormatGraph(s);
  }
  return 0;
}

}  // namespace

DiscoverySnapshot WithoutSelf(const DiscoverySnapshot& s) {
  DiscoverySnapshot out;
  std::set<std::string> self;
  for (const auto& p : s.participants) {
    if (p.self) self.insert(p.guid_prefix);
    else out.participants.push_back(p);
  }
  for (const auto& e : s.endpoints)
    if (!self.count(e.participant_prefix)) out.endpoints.push_back(e);
  return out;
}

std::string FormatParticipants(const DiscoverySnapshot& s) {
  std::vector<std::vector<std::string>> rows{{"PARTICIPANT", "VENDOR", "GUID PREFIX", "WRITERS", "READERS"}};
  for (const auto& p : s.participants) {
    int w = 0, r = 0;
    for (const auto& e : s.endpoints)
      if (e.participant_prefix == p.guid_prefix) ++(e.is_writer ? w : r);
    rows.push_back({(p.name.empty() ? "(unnamed)" : p.name) + (p.self ? " (self)" : ""), p.vendor, p.guid_prefix,
                    std::to_string(w), std::to_string(r)});
  }
  return Table(rows) + std::to_string(s.participants.size()) + " participant(s)\n";
}

std::string FormatTopics(const DiscoverySnapshot& s) {
  const auto labels = Labels(s);
  std::vector<std::vector<std::string>> rows{{"TOPIC", "TYPE", "WRITERS", "READERS"}};
  const auto topics = ByTopic(s);
  for (const auto& [topic, eps] : topics) {
    std::set<std::string> types, writers, readers;
    for (const auto* e : eps) {
      types.insert(e->type);
      (e->is_writer ? writers : readers).insert(labels.at(e->participant_prefix));
    }
    rows.push_back({topic, Join(types, " | ") + (types.size() > 1 ? " (TYPE MISMATCH)" : ""), Join(writers),
                    Join(readers)});
  }
  return Table(rows) + std::to_string(topics.size()) + " topic(s)\n";
}

std::string FormatGraph(const DiscoverySnapshot& s) {
  std::map<std::string, const DiscoveredParticipant*> parts;
  for (const auto& p : s.participants) parts[p.guid_prefix] = &p;
  std::ostringstream out;
  std::vector<std::vector<std::string>> rows;
  for (const auto& p : s.participants)
    rows.push_back({"  " + (p.name.empty() ? "(unnamed)" : p.name), p.vendor, p.guid_prefix, p.self ? "(self)" : ""});
  out << "participants:\n" << Table(rows);
  out << "topics:\n";
  for (const auto& [topic, eps] : ByTopic(s)) {
    std::set<std::string> types;
    bool any_writer = false, any_reader = false, volatile_writer = false, durable_reader = false;
    for (const auto* e : eps) {
      types.insert(e->type);
      any_writer |= e->is_writer;
      any_reader |= !e->is_writer;
      volatile_writer |= e->is_writer && !e->transient_local;
      durable_reader |= !e->is_writer && e->transient_local;
    }
    out << "  " << topic << "  [" << Join(types, " | ") << "]\n";
    for (const auto* e : eps) {
      const DiscoveredParticipant* p = parts.at(e->participant_prefix);
      out << "    " << (e->is_writer ? "writer" : "reader") << "  " << (p->name.empty() ? "(unnamed)" : p->name)
          << " (" << p->vendor << " " << p->guid_prefix << ")  " << e->type << "  " << QosText(*e) << "\n";
    }
    if (types.size() > 1) out << "    WARNING: several types on one topic; endpoints of different types never match\n";
    if (!any_reader) out << "    note: no reader\n";
    if (!any_writer) out << "    note: no writer\n";
    if (volatile_writer && durable_reader)
      out << "    WARNING: a transient-local reader does not match a volatile writer\n";
  }
  return out.str();
}

Json SnapshotJson(const DiscoverySnapshot& s) {
  const auto labels = Labels(s);
  Json parts = Json::array();
  for (const auto& p : s.participants)
    parts.push_back({{"name", p.name}, {"vendor", p.vendor}, {"guid_prefix", p.guid_prefix}, {"self", p.self}});
  Json topics = Json::array();
  for (const auto& [topic, eps] : ByTopic(s)) {
    Json t = {{"topic", topic}, {"types", Json::array()}, {"writers", Json::array()}, {"readers", Json::array()}};
    std::set<std::string> types;
    for (const auto* e : eps) {
      types.insert(e->type);
      Json ej = {{"participant", labels.at(e->participant_prefix)}, {"participant_guid_prefix", e->participant_prefix},
                 {"guid", e->guid}, {"type", e->type}, {"reliable", e->reliable},
                 {"transient_local", e->transient_local}, {"partitions", e->partitions}};
      t[e->is_writer ? "writers" : "readers"].push_back(std::move(ej));
    }
    for (const auto& ty : types) t["types"].push_back(ty);
    topics.push_back(std::move(t));
  }
  return {{"participants", parts}, {"topics", topics}};
}

void AddDiscoveryCommands(CLI::App& app, Runner* run) {
  struct Args {
    DdsFlags dds;
    int wait_ms = 2000;
    bool json = false;
    bool include_self = false;
  };
  static const char* kHelp[][2] = {
      {"graph", "topics with every writer/reader, their participants and QoS, and mismatch warnings"},
      {"participants", "live DDS participants: name, vendor, GUID prefix"},
      {"topics", "live topics: type name, writing and reading participants"},
  };
  for (const auto& h : kHelp) {
    auto args = std::make_shared<Args>();
    CLI::App* sub = app.add_subcommand(h[0], h[1]);
    AddDdsFlags(sub, &args->dds);
    sub->add_option("--wait-ms", args->wait_ms, "how long to listen to discovery before answering")
        ->capture_default_str()
        ->check(CLI::Range(0, 600000));
    sub->add_flag("--json", args->json, "JSON instead of a table");
    sub->add_flag("--include-self", args->include_self, "also list the inspector's own participant");
    const std::string what = h[0];
    sub->callback([run, args, what] {
      *run = [args, what] { return RunDiscovery(what, args->dds, args->wait_ms, args->json, args->include_self); };
    });
  }
}

}  // namespace lamem::inspect

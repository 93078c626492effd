#include "common/transport/discovery.h"

#include <algorithm>
#include <cstdio>
#include <set>
#include <tuple>

namespace lamem::transport {

std::unique_ptr<DiscoveryMonitor> DiscoveryMonitor::Create(const Options& options) {
  switch (options.vendor) {
    case Vendor::kFastDds: return CreateFastDdsDiscoveryMonitor(options);
    case Vendor::kCyclone: return CreateCycloneDiscoveryMonitor(options);
  }
  throw TransportError("unknown vendor");
}

std::string HexBytes(const unsigned char* bytes, size_t n) {
  static const char* kDigits = "0123456789abcdef";
  std::string s;
  s.reserve(2 * n);
  for (size_t i = 0; i < n; ++i) {
    s.push_back(kDigits[bytes[i] >> 4]);
    s.push_back(kDigits[bytes[i] & 15]);
  }
  return s;
}

std::string DdsVendorName(unsigned char hi, unsigned char lo) {
  if (hi == 0x01) {
    switch (lo) {
      case 0x01: return "rti-connext";
      case 0x02: return "opensplice";
      case 0x03: return "opendds";
      case 0x0f: return "fastdds";
      case 0x10: return "cyclone";
      case 0x12: return "connext-micro";
    }
  }
  char buf[32];
  std::snprintf(buf, sizeof buf, "vendor 0x%02x%02x", hi, lo);
  return buf;
}

void Normalize(DiscoverySnapshot* s) {
  std::sort(s->participants.begin(), s->participants.end(), [](const auto& a, const auto& b) {
    return std::tie(a.name, a.guid_prefix) < std::tie(b.name, b.guid_prefix);
  });
  std::set<std::string> live;
  for (const auto& p : s->participants) live.insert(p.guid_prefix);
  auto& e = s->endpoints;
  e.erase(std::remove_if(e.begin(), e.end(), [&](const auto& x) { return !live.count(x.participant_prefix); }),
          e.end());
  std::sort(e.begin(), e.end(), [](const auto& a, const auto& b) {
    return std::make_tuple(a.topic, !a.is_writer, a.participant_prefix, a.guid) <
           std::make_tuple(b.topic, !b.is_writer, b.participant_prefix, b.guid);
  });
}

}  // namespace lamem::transport

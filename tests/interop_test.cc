// Cross-vendor and cross-process conformance of the transport.
//
// Fast DDS and Cyclone DDS must exchange every message type byte-identically,
// from empty payloads to 8 MB tensors, keep keyed instances apart, serve
// transient-local late joiners the same way, and respect partitions. The
// cross-process cases run a real `lamem-echo` child process.
#include <gtest/gtest.h>

#include <chrono>
#include <memory>
#include <string>
#include <thread>

#include "common/transport/message_types.h"
#include "common/transport/transport.h"
#include "tests/support/collector.h"
#include "common/subprocess.h"
#include "tests/support/samples.h"
#include "tests/support/test_domain.h"

namespace lamem {
namespace {

using namespace std::chrono_literals;
using transport::Participant;
using transport::Qos;
using transport::Vendor;
using testing::Collector;
using testing::MakeSample;

std::unique_ptr<Participant> Make(Vendor v, std::vector<std::string> partitions = {}) {
  transport::Options o;
  o.vendor = v;
  o.domain_id = testing::ClaimTestDomain();
  o.loopback_only = true;
  o.partitions = std::move(partitions);
  o.participant_name = std::string("interop-") + transport::VendorName(v);
  return Participant::Create(o);
}

// Sends `sample` until the reader has a sample equal to it. Resending covers
// the documented loss of the first samples right after matching; equality is
// checked on every field, payload bytes included.
template <class T>
::testing::AssertionResult Deliver(transport::Writer<T>& w, Collector<T>& c, const T& sample,
                                   std::chrono::milliseconds timeout = 15s) {
  auto deadline = std::chrono::steady_clock::now() + timeout;
  while (std::chrono::steady_clock::now() < deadline) {
    if (!w.Write(sample)) return ::testing::AssertionFailure() << "Write failed";
    if (c.WaitFor([&](const T& m) { return m == sample; }, 1s)) return ::testing::AssertionSuccess();
  }
  return ::testing::AssertionFailure() << "no identical sample within timeout; got " << c.Size() << " samples";
}

struct Pairing {
  Vendor writer;
  Vendor reader;
};
std::string Name(const ::testing::TestParamInfo<Pairing>& p) {
  return std::string(transport::VendorName(p.param.writer)) + "_to_" + transport::VendorName(p.param.reader);
}

class CrossVendor : public ::testing::TestWithParam<Pairing> {};

TEST_P(CrossVendor, EveryTypeEveryPayloadSize) {
  auto wp = Make(GetParam().writer);
  auto rp = Make(GetParam().reader);
  int n = 0;
  transport::ForEachMessageType([&](auto tag) {
    using T = typename decltype(tag)::type;
    const std::string topic = std::string("lamem/test/xv/") + transport::ShortTypeName(transport::KindOf<T>::value);
    Collector<T> got;
    auto r = rp->CreateReader<T>(topic, Qos::kStream, got.Callback());
    auto w = wp->CreateWriter<T>(topic, Qos::kStream);
    ASSERT_TRUE(w->WaitForReaders(1, 10s)) << topic;
    ASSERT_TRUE(r->WaitForWriters(1, 10s)) << topic;
    for (size_t bytes : {size_t{0}, size_t{4} << 10, size_t{1} << 20, size_t{8} << 20}) {
      T sample = MakeSample<T>(1000 + n++, bytes);
      EXPECT_TRUE(Deliver(*w, got, sample)) << topic << " payload " << bytes;
    }
  });
}

TEST_P(CrossVendor, KeyedLateJoinerGetsLatestOfEachKey) {
  auto wp = Make(GetParam().writer);
  auto rp = Make(GetParam().reader);
  const std::string topic = "lamem/test/xv/late";
  auto w = wp->CreateWriter<msg::VaultState>(topic, Qos::kState);
  msg::VaultState a1 = MakeSample<msg::VaultState>(2, 100), a2 = a1, b1 = MakeSample<msg::VaultState>(3, 60);
  a1.episode_id = 11; a2.episode_id = 11; b1.episode_id = 22;
  a1.last_step = 1; a2.last_step = 2; b1.last_step = 7;
  // A first reader proves the samples reached the network before the late one joins.
  Collector<msg::VaultState> early;
  auto r0 = rp->CreateReader<msg::VaultState>(topic, Qos::kState, early.Callback());
  ASSERT_TRUE(w->WaitForReaders(1, 10s));
  for (auto* m : {&a1, &a2, &b1}) ASSERT_TRUE(w->Write(*m));
  ASSERT_TRUE(early.WaitFor([&](const msg::VaultState& m) { return m == b1; }, 10s));

  Collector<msg::VaultState> late;
  auto r1 = rp->CreateReader<msg::VaultState>(topic, Qos::kState, late.Callback());
  ASSERT_TRUE(late.WaitFor([&](const msg::VaultState& m) { return m == a2; }, 10s)) << "latest of key 11";
  ASSERT_TRUE(late.WaitFor([&](const msg::VaultState& m) { return m == b1; }, 10s)) << "latest of key 22";
  std::this_thread::sleep_for(300ms);
  for (const auto& m : late.Items()) EXPECT_FALSE(m == a1) << "keep-last 1 per key: stale sample replayed";
  EXPECT_EQ(late.Size(), 2u);
}

TEST_P(CrossVendor, PartitionsIsolate) {
  auto wa = Make(GetParam().writer, {"shard-0"});
  auto rb = Make(GetParam().reader, {"shard-1"});
  auto ra = Make(GetParam().reader, {"shard-0"});
  const std::string topic = "lamem/test/xv/partition";
  Collector<msg::ActionChunk> in_a, in_b;
  auto r_a = ra->CreateReader<msg::ActionChunk>(topic, Qos::kStream, in_a.Callback());
  auto r_b = rb->CreateReader<msg::ActionChunk>(topic, Qos::kStream, in_b.Callback());
  auto w = wa->CreateWriter<msg::ActionChunk>(topic, Qos::kStream);
  ASSERT_TRUE(w->WaitForReaders(1, 10s));
  msg::ActionChunk c = MakeSample<msg::ActionChunk>(5, 448);
  ASSERT_TRUE(Deliver(*w, in_a, c));
  std::this_thread::sleep_for(500ms);
  EXPECT_EQ(in_b.Size(), 0u) << "a reader in another partition received data";
  EXPECT_EQ(w->MatchedReaders(), 1);
}

INSTANTIATE_TEST_SUITE_P(Pairs, CrossVendor,
                         ::testing::Values(Pairing{Vendor::kFastDds, Vendor::kCyclone},
                                           Pairing{Vendor::kCyclone, Vendor::kFastDds}),
                         Name);

// Two processes: this test on vendor `writer`, a lamem-echo child on vendor
// `reader`, every type out and back (so each direction crosses a process).
class CrossProcess : public ::testing::TestWithParam<Pairing> {};

TEST_P(CrossProcess, EchoEveryType) {
  const uint32_t domain = testing::ClaimTestDomain();
  const std::string dir = MakeTempDir("lamem-interop");
  ChildProcess echo({"lamem-echo", "--vendor", transport::VendorName(GetParam().reader), "--domain",
                              std::to_string(domain), "--in", "lamem/test/cp/in", "--out", "lamem/test/cp/out",
                              "--stdin-exit"},
                             dir + "/echo.log");
  ASSERT_TRUE(echo.WaitForLine("READY", 20s)) << echo.ReadLog();
  auto p = Make(GetParam().writer);
  int n = 0;
  transport::ForEachMessageType([&](auto tag) {
    using T = typename decltype(tag)::type;
    const std::string name = transport::ShortTypeName(transport::KindOf<T>::value);
    Collector<T> back;
    auto r = p->CreateReader<T>("lamem/test/cp/out/" + name, Qos::kStream, back.Callback());
    auto w = p->CreateWriter<T>("lamem/test/cp/in/" + name, Qos::kStream);
    ASSERT_TRUE(w->WaitForReaders(1, 10s)) << name;
    ASSERT_TRUE(r->WaitForWriters(1, 10s)) << name;
    for (size_t bytes : {size_t{0}, size_t{256} << 10, size_t{8} << 20}) {
      EXPECT_TRUE(Deliver(*w, back, MakeSample<T>(500 + n++, bytes))) << name << " payload " << bytes;
    }
  });
  EXPECT_TRUE(echo.Running()) << echo.ReadLog();
}

INSTANTIATE_TEST_SUITE_P(Pairs, CrossProcess,
                         ::testing::Values(Pairing{Vendor::kFastDds, Vendor::kFastDds},
                                           Pairing{Vendor::kCyclone, Vendor::kCyclone},
                                           Pairing{Vendor::kFastDds, Vendor::kCyclone},
                                           Pairing{Vendor::kCyclone, Vendor::kFastDds}),
                         Name);

}  // namespace
}  // namespace lamem

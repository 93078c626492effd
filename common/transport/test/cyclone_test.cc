// What only the Cyclone DDS backend does: several participants sharing one
// Cyclone domain, endpoints outliving their participant, its domain and
// topic errors, configuration isolation from CYCLONEDDS_URI, the domain XML,
// the shared-memory guard, and an in-process round-trip figure. What every
// vendor and vendor pair must do is conformance_test.cc.
#include <atomic>
#include <chrono>
#include <cstdlib>
#include <memory>
#include <string>
#include <thread>
#include <vector>

#include <gtest/gtest.h>

#include "common/log.h"
#include "common/transport/cyclone/cyclone_domain.h"
#include "common/transport/message_types.h"
#include "common/transport/transport.h"
#include "tests/support/collector.h"
#include "tests/support/samples.h"
#include "tests/support/test_domain.h"

namespace lamem::transport {
namespace {

using namespace std::chrono_literals;
using testing::Collector;

Options TestOptions(std::vector<std::string> partitions = {}) {
  Options o;
  o.vendor = Vendor::kCyclone;
  o.domain_id = lamem::testing::ClaimTestDomain();
  o.loopback_only = true;
  o.partitions = std::move(partitions);
  o.participant_name = "cyclone_test";
  return o;
}

// Reliable+volatile can drop samples written right after matching: wait for
// both sides to match, settle, and resend (the reader keeps the first copy).
template <class T>
bool SendUntilReceived(Writer<T>& w, Reader<T>& r, Collector<T>& c, const T& m,
                       const std::function<bool(const T&)>& pred) {
  if (!w.WaitForReaders(1, 5s) || !r.WaitForWriters(1, 5s)) return false;
  std::this_thread::sleep_for(150ms);
  for (int attempt = 0; attempt < 5; ++attempt) {
    if (!w.Write(m)) return false;
    if (c.WaitFor(pred, 2s)) return true;
  }
  return false;
}

template <class T>
void ExpectRoundTrip(Participant& p, const std::string& topic, const T& sent) {
  Collector<T> got;
  auto r = p.CreateReader<T>(topic, Qos::kStream, got.Callback());
  auto w = p.CreateWriter<T>(topic, Qos::kStream);
  ASSERT_TRUE(SendUntilReceived<T>(*w, *r, got, sent, [](const T&) { return true; })) << topic;
  T first = got.Items().front();
  EXPECT_TRUE(first == sent) << topic;
}

TEST(CycloneTest, TwoParticipantsOneDomain) {
  auto o = TestOptions();
  auto p1 = CreateCycloneParticipant(o);
  auto p2 = CreateCycloneParticipant(o);
  Collector<msg::Observation> got;
  auto r = p2->CreateReader<msg::Observation>("test/two", Qos::kStream, got.Callback());
  auto w = p1->CreateWriter<msg::Observation>("test/two", Qos::kStream);
  auto obs = lamem::testing::MakeSample<msg::Observation>(11, 30000);
  ASSERT_TRUE(SendUntilReceived<msg::Observation>(*w, *r, got, obs, [](const msg::Observation&) { return true; }));
  EXPECT_TRUE(got.Items().front() == obs);
  EXPECT_EQ(r->MatchedWriters(), 1);
  // The domain outlives p1 while p2 holds it, and is recreated afterwards.
  w.reset();
  p1.reset();
  EXPECT_TRUE(PollUntil([&] { return r->MatchedWriters() == 0; }, 5s));
  r.reset();
  p2.reset();
  auto p3 = CreateCycloneParticipant(o);
  ExpectRoundTrip<msg::Heartbeat>(*p3, "test/two/again", lamem::testing::MakeSample<msg::Heartbeat>(2, 0));
}

TEST(CycloneTest, BadDomainOrTopicIsATransportError) {
  Options o = TestOptions();
  o.domain_id = 5000;  // beyond what the RTPS port mapping allows
  EXPECT_THROW(CreateCycloneParticipant(o), TransportError);
  auto p = CreateCycloneParticipant(TestOptions());
  EXPECT_THROW(p->CreateWriter<msg::Heartbeat>("bad topic*name?", Qos::kStream), TransportError);
}

TEST(CycloneTest, SameDomainWithOtherNetworkOptionsIsRefused) {
  auto o = TestOptions();
  auto p = CreateCycloneParticipant(o);
  o.loopback_only = false;
  EXPECT_THROW(CreateCycloneParticipant(o), TransportError);
}

// dds_create_domain() with lamem's XML must ignore CYCLONEDDS_URI: this one
// names an interface that does not exist, so honouring it would fail.
TEST(CycloneTest, UserCycloneUriDoesNotOverrideLamemConfig) {
  const char* bad =
      "<CycloneDDS><Domain Id=\"any\"><General><Interfaces><NetworkInterface name=\"lamem-no-such-if0\"/>"
      "</Interfaces></General></Domain></CycloneDDS>";
  ::setenv("CYCLONEDDS_URI", bad, 1);
  std::unique_ptr<Participant> p;
  EXPECT_NO_THROW(p = CreateCycloneParticipant(TestOptions()));
  ::unsetenv("CYCLONEDDS_URI");
  if (p) ExpectRoundTrip<msg::Heartbeat>(*p, "test/uri", lamem::testing::MakeSample<msg::Heartbeat>(4, 0));
}

TEST(CycloneTest, DomainXmlFollowsOptions) {
  Options o = TestOptions();
  std::string lo = cyclone::DomainXml(o);
  EXPECT_NE(lo.find("<NetworkInterface address=\"127.0.0.1\"/>"), std::string::npos);
  EXPECT_NE(lo.find("<AllowMulticast>false</AllowMulticast>"), std::string::npos);
  EXPECT_NE(lo.find("<MaxAutoParticipantIndex>20</MaxAutoParticipantIndex>"), std::string::npos);
  EXPECT_NE(lo.find("<Peer Address=\"127.0.0.1\"/>"), std::string::npos);
  EXPECT_NE(lo.find("<FragmentSize>65000B</FragmentSize>"), std::string::npos);
  EXPECT_EQ(lo.find("SharedMemory"), std::string::npos);
  o.loopback_only = false;
  std::string any = cyclone::DomainXml(o);
  EXPECT_EQ(any.find("127.0.0.1"), std::string::npos);
  EXPECT_EQ(any.find("AllowMulticast"), std::string::npos);
}

// Without a reachable RouDi, asking for shared memory must fail at once with
// a message that says how to fix it (Cyclone itself would abort after ~60 s).
TEST(CycloneTest, SharedMemoryWithoutRouDiIsAClearError) {
  if (cyclone::RouDiProblem().empty()) GTEST_SKIP() << "an iox-roudi is running on this host";
  Options o = TestOptions();
  o.shared_memory = true;
  try {
    CreateCycloneParticipant(o);
    FAIL() << "expected TransportError";
  } catch (const TransportError& e) {
    EXPECT_NE(std::string(e.what()).find("iox-roudi"), std::string::npos) << e.what();
  }
}

// With a RouDi running (skipped otherwise): shared memory works, and a sample
// larger than the configured largest iceoryx chunk fails its Write() instead
// of letting iceoryx abort the process.
TEST(CycloneTest, SharedMemoryRoundTripAndChunkGuard) {
  if (!cyclone::RouDiProblem().empty()) GTEST_SKIP() << "no iox-roudi running: " << cyclone::RouDiProblem();
  ::setenv("LAMEM_IOX_MAX_CHUNK_BYTES", "65536", 1);
  Options o = TestOptions();
  o.shared_memory = true;
  auto p = CreateCycloneParticipant(o);
  ::unsetenv("LAMEM_IOX_MAX_CHUNK_BYTES");
  ExpectRoundTrip<msg::ActionChunk>(*p, "test/shm", lamem::testing::MakeSample<msg::ActionChunk>(8, 4096));
  auto w = p->CreateWriter<msg::ActionChunk>("test/shm/big", Qos::kStream);
  EXPECT_FALSE(w->Write(lamem::testing::MakeSample<msg::ActionChunk>(8, 1u << 20)));
}

// Sanity number, not an assertion: 1 MB ping-pong between two participants
// of this process (Cyclone delivers in-process without the network).
TEST(CycloneTest, PrintOneMegabyteRoundTrip) {
  auto o = TestOptions();
  auto a = CreateCycloneParticipant(o);
  auto b = CreateCycloneParticipant(o);
  auto pong_w = b->CreateWriter<msg::ActionTokens>("test/rtt/pong", Qos::kStream);
  auto ping_r = b->CreateReader<msg::ActionTokens>("test/rtt/ping", Qos::kStream,
                                                   [&](msg::ActionTokens&& m) { pong_w->Write(m); });
  std::mutex mu;
  std::condition_variable cv;
  int32_t last = -1;
  auto pong_r = a->CreateReader<msg::ActionTokens>("test/rtt/pong", Qos::kStream, [&](msg::ActionTokens&& m) {
    std::lock_guard<std::mutex> lock(mu);
    last = m.step;
    cv.notify_all();
  });
  auto ping_w = a->CreateWriter<msg::ActionTokens>("test/rtt/ping", Qos::kStream);
  ASSERT_TRUE(ping_w->WaitForReaders(1, 5s) && pong_w->WaitForReaders(1, 5s));
  std::this_thread::sleep_for(200ms);
  msg::ActionTokens m = lamem::testing::MakeSample<msg::ActionTokens>(9, 0);
  m.action_tokens = lamem::testing::MakeTensor(9, 1u << 14, 16);  // 16384 x 16 f32 = 1 MiB
  std::vector<double> us;
  for (int i = 0; i < 60; ++i) {
    m.step = i;
    auto t0 = std::chrono::steady_clock::now();
    ASSERT_TRUE(ping_w->Write(m));
    std::unique_lock<std::mutex> lock(mu);
    if (!cv.wait_for(lock, 2s, [&] { return last == i; })) continue;  // a lost sample: skip it
    us.push_back(std::chrono::duration<double, std::micro>(std::chrono::steady_clock::now() - t0).count());
  }
  ASSERT_GE(us.size(), 30u);
  std::sort(us.begin() + 0, us.end());
  std::printf("[cyclone] 1 MiB in-process round trip: p50 %.0f us, min %.0f us (%zu samples)\n", us[us.size() / 2],
              us.front(), us.size());
}

}  // namespace
}  // namespace lamem::transport

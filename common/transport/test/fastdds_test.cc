// What only the Fast DDS backend does, in one process on a private domain,
// loopback only: its topic-name and type-conflict errors, endpoints outliving
// their participant, UDP and shared-memory round trips, multicast discovery,
// and its intraprocess path. Writer and reader live on different
// participants and the intraprocess shortcut is off (fastdds_intraprocess.h)
// except in the one test that covers it. What every vendor and vendor pair
// must do is conformance_test.cc.
#include <gtest/gtest.h>

#include <algorithm>
#include <atomic>
#include <chrono>
#include <condition_variable>
#include <cstdio>
#include <cstdlib>
#include <dirent.h>
#include <mutex>
#include <stdexcept>
#include <string>
#include <thread>
#include <vector>

#include "common/messages.h"
#include "common/transport/message_types.h"
#include "common/transport/test/fastdds_intraprocess.h"
#include "common/transport/transport.h"
#include "tests/support/collector.h"
#include "tests/support/samples.h"
#include "tests/support/test_domain.h"

namespace lamem::transport {
namespace {

using namespace std::chrono_literals;
using Clock = std::chrono::steady_clock;

using testing::SetFastDdsIntraprocess;
using lamem::testing::Collector;

Options TestOptions(std::vector<std::string> partitions = {}, bool shm = false) {
  Options o;
  o.vendor = Vendor::kFastDds;
  o.domain_id = testing::ClaimTestDomain();
  o.loopback_only = true;
  o.shared_memory = shm;
  o.partitions = std::move(partitions);
  return o;
}

// Both sides matched, then a grace period: reliable+volatile can drop the
// first samples written right after matching (dds.md).
template <class T>
void WaitMatched(const Writer<T>& w, const Reader<T>& r) {
  ASSERT_TRUE(w.WaitForReaders(1, 10s)) << "writer never matched";
  ASSERT_TRUE(r.WaitForWriters(1, 10s)) << "reader never matched";
  std::this_thread::sleep_for(150ms);
}

class FastDdsTest : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    pub_ = CreateFastDdsParticipant(TestOptions()).release();
    sub_ = CreateFastDdsParticipant(TestOptions()).release();
  }
  static void TearDownTestSuite() {
    delete pub_;
    delete sub_;
  }
  static Participant* pub_;
  static Participant* sub_;
};
Participant* FastDdsTest::pub_ = nullptr;
Participant* FastDdsTest::sub_ = nullptr;

// ---- error handling ----------------------------------------------------------------

TEST_F(FastDdsTest, TopicWithTwoTypesIsRejected) {
  auto w = pub_->CreateWriter<msg::Observation>("test/conflict", Qos::kStream);
  EXPECT_THROW(pub_->CreateReader<msg::ActionChunk>("test/conflict", Qos::kStream, [](msg::ActionChunk&&) {}),
               TransportError);
  // The same type on the same topic in one participant is fine.
  Collector<msg::Observation> inbox;
  auto r = pub_->CreateReader<msg::Observation>("test/conflict", Qos::kStream, inbox.Callback());
  EXPECT_NE(r, nullptr);
}

TEST_F(FastDdsTest, EmptyTopicNameIsAnError) {
  EXPECT_THROW(pub_->CreateWriter<msg::Heartbeat>("", Qos::kState), TransportError);
  EXPECT_THROW(sub_->CreateReader<msg::Heartbeat>("", Qos::kState, [](msg::Heartbeat&&) {}), TransportError);
}

// ---- transports ------------------------------------------------------------------

int CountShmSegments() {
  int n = 0;
  if (DIR* d = opendir("/dev/shm")) {
    while (dirent* e = readdir(d)) n += std::string(e->d_name).rfind("fastrtps_", 0) == 0;
    closedir(d);
  }
  return n;
}

// Median round trip of `bytes`-sized ActionChunks: ping on one topic, the
// peer echoes on another. Printed, not asserted: a sanity number, not a bench.
double MedianRoundTripUs(Participant* a, Participant* b, const std::string& prefix, uint32_t bytes, int iters) {
  auto ping_w = a->CreateWriter<msg::ActionChunk>(prefix + "/ping", Qos::kStream);
  auto pong_w = b->CreateWriter<msg::ActionChunk>(prefix + "/pong", Qos::kStream);
  auto* pong_raw = pong_w.get();
  auto echo = b->CreateReader<msg::ActionChunk>(prefix + "/ping", Qos::kStream,
                                                [pong_raw](msg::ActionChunk&& c) { pong_raw->Write(c); });
  Collector<msg::ActionChunk> inbox;
  auto pong_r = a->CreateReader<msg::ActionChunk>(prefix + "/pong", Qos::kStream, inbox.Callback());
  EXPECT_TRUE(ping_w->WaitForReaders(1, 10s) && pong_w->WaitForReaders(1, 10s));
  std::this_thread::sleep_for(200ms);
  msg::ActionChunk c;
  c.actions = testing::MakeTensor(1, bytes / 64, 16);
  std::vector<double> us;
  for (int i = 0; i < iters; ++i) {
    c.step = i;
    auto t0 = Clock::now();
    if (!ping_w->Write(c) || !inbox.WaitCount(1, 5s)) return -1;
    us.push_back(std::chrono::duration<double, std::micro>(Clock::now() - t0).count());
    auto got = inbox.Take();
    if (got[0].step != i || !(got[0].actions == c.actions)) return -1;
  }
  std::sort(us.begin(), us.end());
  return us[us.size() / 2];
}

TEST_F(FastDdsTest, UdpRoundTripTiming) {
  for (uint32_t bytes : {4096u, 1u << 20}) {
    double us = MedianRoundTripUs(pub_, sub_, "test/rtt/udp/" + std::to_string(bytes), bytes, 30);
    ASSERT_GT(us, 0) << "round trip failed";
    std::printf("[fastdds udp] %u B round trip p50 = %.0f us\n", bytes, us);
  }
}

TEST(FastDdsShmTest, SharedMemoryRoundTrips) {
  const int before = CountShmSegments();
  auto a = CreateFastDdsParticipant(TestOptions({}, /*shm=*/true));
  auto b = CreateFastDdsParticipant(TestOptions({}, /*shm=*/true));
  EXPECT_GT(CountShmSegments(), before) << "no Fast DDS shared-memory segment appeared";
  for (uint32_t bytes : {4096u, 1u << 20, 8u << 20}) {
    double us = MedianRoundTripUs(a.get(), b.get(), "test/rtt/shm/" + std::to_string(bytes), bytes, 20);
    ASSERT_GT(us, 0) << bytes << " B over SHM failed";
    std::printf("[fastdds shm] %u B round trip p50 = %.0f us\n", bytes, us);
  }
}

// Multicast discovery on every interface touches the host's network, so it
// runs only on request: LAMEM_TEST_ANY_NETWORK=1.
TEST(FastDdsAnyNetworkTest, RoundTripsWithMulticastDiscovery) {
  const char* on = std::getenv("LAMEM_TEST_ANY_NETWORK");
  if (on == nullptr || std::string(on) != "1") GTEST_SKIP() << "set LAMEM_TEST_ANY_NETWORK=1 to run";
  Options o = TestOptions();
  o.loopback_only = false;
  auto a = CreateFastDdsParticipant(o);
  auto b = CreateFastDdsParticipant(o);
  double us = MedianRoundTripUs(a.get(), b.get(), "test/rtt/any", 4096, 10);
  ASSERT_GT(us, 0) << "round trip failed with multicast discovery";
  std::printf("[fastdds any-network] 4096 B round trip p50 = %.0f us\n", us);
}

TEST(FastDdsIntraprocessTest, RoundTripsWithIntraprocessDelivery) {
  SetFastDdsIntraprocess(true);
  {
    auto a = CreateFastDdsParticipant(TestOptions());
    auto b = CreateFastDdsParticipant(TestOptions());
    Collector<msg::MemoryTokens> inbox;
    auto r = b->CreateReader<msg::MemoryTokens>("test/intra", Qos::kStream, inbox.Callback());
    auto w = a->CreateWriter<msg::MemoryTokens>("test/intra", Qos::kStream);
    WaitMatched(*w, *r);
    auto m = testing::MakeSample<msg::MemoryTokens>(99, 1 << 20);
    ASSERT_TRUE(w->Write(m));
    ASSERT_TRUE(inbox.WaitCount(1, 5s));
    EXPECT_TRUE(inbox.Take()[0] == m);
  }
  SetFastDdsIntraprocess(false);
}

}  // namespace
}  // namespace lamem::transport

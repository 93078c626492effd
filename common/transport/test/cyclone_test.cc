// Cyclone DDS backend: in-process round trips of every message type, tensor
// sizes, keyed transient-local state, partitions, callback exceptions,
// reader destruction, several participants per domain, configuration
// isolation from CYCLONEDDS_URI, and the shared-memory guard.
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

TEST(CycloneTest, EveryTypeRoundTrips) {
  auto p = CreateCycloneParticipant(TestOptions());
  int n = 0;
  ForEachMessageType([&](auto tag) {
    using T = typename decltype(tag)::type;
    const std::string topic = std::string("test/all/") + ShortTypeName(KindOf<T>::value);
    ExpectRoundTrip<T>(*p, topic, lamem::testing::MakeSample<T>(1000 + n++, 4096));
  });
  EXPECT_EQ(n, 9);
}

// Empty containers and empty strings survive too (null/zero-length buffers).
TEST(CycloneTest, DefaultConstructedMessagesRoundTrip) {
  auto p = CreateCycloneParticipant(TestOptions());
  ForEachMessageType([&](auto tag) {
    using T = typename decltype(tag)::type;
    ExpectRoundTrip<T>(*p, std::string("test/empty/") + ShortTypeName(KindOf<T>::value), T{});
  });
}

// The robot's state, the state token and every ActionChunk.representation
// code (an unknown one too: it travels raw, the receiver rejects it).
TEST(CycloneTest, StateAndRepresentationRoundTrip) {
  auto p = CreateCycloneParticipant(TestOptions());
  msg::Observation o = lamem::testing::MakeSample<msg::Observation>(3, 64);
  o.state = {0.125f, -0.25f, 0.0625f, 0.056f};
  ExpectRoundTrip<msg::Observation>(*p, "test/state/obs", o);
  msg::EncodedObservation e = lamem::testing::MakeSample<msg::EncodedObservation>(5, 64);
  e.state_tokens = lamem::testing::MakeTensor(9, 1, 16);
  ExpectRoundTrip<msg::EncodedObservation>(*p, "test/state/enc", e);
  for (uint8_t code : {uint8_t{0}, uint8_t{1}, uint8_t{200}}) {
    msg::ActionChunk c = lamem::testing::MakeSample<msg::ActionChunk>(7, 448);
    c.representation = code;
    ExpectRoundTrip<msg::ActionChunk>(*p, "test/state/chunk" + std::to_string(code), c);
  }
}

TEST(CycloneTest, TensorPayloadsAreByteIdentical) {
  auto p = CreateCycloneParticipant(TestOptions());
  Collector<msg::ActionTokens> got;
  auto r = p->CreateReader<msg::ActionTokens>("test/tensor", Qos::kStream, got.Callback());
  auto w = p->CreateWriter<msg::ActionTokens>("test/tensor", Qos::kStream);
  const size_t sizes[] = {0, 4096, 1u << 20, 8u << 20};
  int step = 0;
  for (size_t bytes : sizes) {
    msg::ActionTokens m;
    m.episode_id = 42;
    m.step = step++;
    m.seed = -7;
    m.action_tokens.dtype = DType::kU8;
    m.action_tokens.shape = {static_cast<uint32_t>(bytes / 64), 64};
    m.action_tokens.data.resize(bytes);
    for (size_t i = 0; i < bytes; ++i) m.action_tokens.data[i] = static_cast<uint8_t>((i * 2654435761u) >> 13);
    const int32_t want = m.step;
    ASSERT_TRUE(SendUntilReceived<msg::ActionTokens>(*w, *r, got, m,
                                                    [want](const msg::ActionTokens& a) { return a.step == want; }))
        << bytes << " bytes";
    msg::ActionTokens back;
    ASSERT_TRUE(got.WaitFor([want](const msg::ActionTokens& a) { return a.step == want; }, 1s, &back));
    EXPECT_TRUE(back == m) << bytes << " bytes";
    EXPECT_EQ(back.action_tokens.data.size(), bytes);
  }
}

msg::VaultState Vault(int64_t episode, int32_t step) {
  msg::VaultState v = lamem::testing::MakeSample<msg::VaultState>(static_cast<uint64_t>(episode * 100 + step), 0);
  v.episode_id = episode;
  v.last_step = step;
  return v;
}

TEST(CycloneTest, StateLateJoinerGetsLatestSampleOfEachKey) {
  auto p = CreateCycloneParticipant(TestOptions());
  auto w = p->CreateWriter<msg::VaultState>("test/state", Qos::kState);
  ASSERT_TRUE(w->Write(Vault(1, 1)));
  ASSERT_TRUE(w->Write(Vault(1, 2)));
  ASSERT_TRUE(w->Write(Vault(2, 5)));
  ASSERT_TRUE(w->Write(Vault(1, 3)));
  Collector<msg::VaultState> got;
  auto r = p->CreateReader<msg::VaultState>("test/state", Qos::kState, got.Callback());
  ASSERT_TRUE(got.WaitCount(2, 5s));
  std::this_thread::sleep_for(300ms);  // nothing older may follow
  auto items = got.Items();
  ASSERT_EQ(items.size(), 2u);
  bool saw1 = false, saw2 = false;
  for (const auto& v : items) {
    if (v.episode_id == 1) saw1 = v == Vault(1, 3);
    if (v.episode_id == 2) saw2 = v == Vault(2, 5);
  }
  EXPECT_TRUE(saw1);
  EXPECT_TRUE(saw2);
}

// kControl keeps 16 per key for late joiners (durability-service history).
TEST(CycloneTest, ControlLateJoinerGetsHistory) {
  auto p = CreateCycloneParticipant(TestOptions());
  auto w = p->CreateWriter<msg::EpisodeControl>("test/control", Qos::kControl);
  for (int i = 0; i < 3; ++i) {
    msg::EpisodeControl c = lamem::testing::MakeSample<msg::EpisodeControl>(7, 0);
    c.episode_id = 9;
    c.command = static_cast<uint8_t>(i);
    ASSERT_TRUE(w->Write(c));
  }
  Collector<msg::EpisodeControl> got;
  auto r = p->CreateReader<msg::EpisodeControl>("test/control", Qos::kControl, got.Callback());
  ASSERT_TRUE(got.WaitCount(3, 5s));
  auto items = got.Items();
  ASSERT_EQ(items.size(), 3u);
  for (int i = 0; i < 3; ++i) EXPECT_EQ(items[i].command, i);
}

TEST(CycloneTest, PartitionsIsolate) {
  auto pa = CreateCycloneParticipant(TestOptions({"cell-a"}));
  auto pb = CreateCycloneParticipant(TestOptions({"cell-b"}));
  auto pa2 = CreateCycloneParticipant(TestOptions({"cell-a"}));
  Collector<msg::Heartbeat> in_b, in_a2;
  auto rb = pb->CreateReader<msg::Heartbeat>("test/part", Qos::kStream, in_b.Callback());
  auto ra2 = pa2->CreateReader<msg::Heartbeat>("test/part", Qos::kStream, in_a2.Callback());
  auto w = pa->CreateWriter<msg::Heartbeat>("test/part", Qos::kStream);
  auto hb = lamem::testing::MakeSample<msg::Heartbeat>(3, 0);
  ASSERT_TRUE(SendUntilReceived<msg::Heartbeat>(*w, *ra2, in_a2, hb, [](const msg::Heartbeat&) { return true; }));
  std::this_thread::sleep_for(300ms);
  EXPECT_EQ(w->MatchedReaders(), 1);
  EXPECT_EQ(rb->MatchedWriters(), 0);
  EXPECT_EQ(in_b.Size(), 0u);
}

TEST(CycloneTest, CallbackExceptionDoesNotStopDelivery) {
  auto p = CreateCycloneParticipant(TestOptions());
  std::atomic<int> calls{0};
  Collector<msg::ServiceError> got;
  auto store = got.Callback();
  auto r = p->CreateReader<msg::ServiceError>("test/throw", Qos::kStream, [&](msg::ServiceError&& e) {
    if (calls++ == 0) throw std::runtime_error("boom from a test callback");
    store(std::move(e));
  });
  auto w = p->CreateWriter<msg::ServiceError>("test/throw", Qos::kStream);
  ASSERT_TRUE(w->WaitForReaders(1, 5s));
  std::this_thread::sleep_for(150ms);
  auto e = lamem::testing::MakeSample<msg::ServiceError>(5, 0);
  for (int i = 0; i < 3; ++i) {
    e.step = i;
    ASSERT_TRUE(w->Write(e));
  }
  ASSERT_TRUE(got.WaitCount(2, 5s));
  EXPECT_EQ(calls.load(), 3);
  EXPECT_EQ(got.Items().back().step, 2);
}

TEST(CycloneTest, NoCallbackAfterReaderDestroyed) {
  auto p = CreateCycloneParticipant(TestOptions());
  std::atomic<bool> destroyed{false};
  std::atomic<int> late{0}, calls{0};
  auto r = p->CreateReader<msg::ActionChunk>("test/destroy", Qos::kStream, [&](msg::ActionChunk&&) {
    ++calls;
    std::this_thread::sleep_for(1ms);  // widen the window for a racing delete
    if (destroyed) ++late;
  });
  auto w = p->CreateWriter<msg::ActionChunk>("test/destroy", Qos::kStream);
  ASSERT_TRUE(w->WaitForReaders(1, 5s));
  std::atomic<bool> stop{false};
  std::thread writer([&] {
    auto c = lamem::testing::MakeSample<msg::ActionChunk>(1, 1024);
    while (!stop) {
      w->Write(c);
      std::this_thread::sleep_for(200us);
    }
  });
  ASSERT_TRUE(PollUntil([&] { return calls > 20; }, 5s));
  r.reset();
  destroyed = true;
  std::this_thread::sleep_for(100ms);
  stop = true;
  writer.join();
  EXPECT_EQ(late.load(), 0);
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

// Write() is thread-safe: concurrent writers lose nothing (one key per
// sample, so keep-last never replaces an unacknowledged one).
TEST(CycloneTest, ConcurrentWritesAllArrive) {
  auto p = CreateCycloneParticipant(TestOptions());
  Collector<msg::ActionChunk> got;
  auto r = p->CreateReader<msg::ActionChunk>("test/concurrent", Qos::kStream, got.Callback());
  auto w = p->CreateWriter<msg::ActionChunk>("test/concurrent", Qos::kStream);
  ASSERT_TRUE(w->WaitForReaders(1, 5s));
  std::this_thread::sleep_for(150ms);
  std::atomic<int> failed{0};
  std::vector<std::thread> threads;
  for (int t = 0; t < 4; ++t) {
    threads.emplace_back([&, t] {
      auto c = lamem::testing::MakeSample<msg::ActionChunk>(static_cast<uint64_t>(t), 2048);
      for (int i = 0; i < 50; ++i) {
        c.episode_id = t * 1000 + i;
        if (!w->Write(c)) ++failed;
      }
    });
  }
  for (auto& th : threads) th.join();
  EXPECT_EQ(failed.load(), 0);
  EXPECT_TRUE(got.WaitCount(200, 10s)) << got.Size();
}

// Misuse the contract allows to be survivable: endpoints destroyed after
// their participant must not crash.
TEST(CycloneTest, EndpointsOutlivingParticipantDoNotCrash) {
  auto p = CreateCycloneParticipant(TestOptions());
  Collector<msg::Heartbeat> got;
  auto r = p->CreateReader<msg::Heartbeat>("test/outlive", Qos::kStream, got.Callback());
  auto w = p->CreateWriter<msg::Heartbeat>("test/outlive", Qos::kStream);
  p.reset();
  EXPECT_FALSE(w->Write(lamem::testing::MakeSample<msg::Heartbeat>(1, 0)));
  EXPECT_EQ(w->MatchedReaders(), 0);
  EXPECT_EQ(r->MatchedWriters(), 0);
  w.reset();
  r.reset();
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

// Unit tests of the Fast DDS backend, in one process on a private domain,
// loopback only. Writer and reader live on different participants and Fast
// DDS's intraprocess shortcut is switched off, so samples really cross the
// UDP (or SHM) transport; one test switches it back on to cover that path.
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

#include <fastrtps/xmlparser/XMLProfileManager.h>

#include "common/messages.h"
#include "common/transport/message_types.h"
#include "common/transport/transport.h"
#include "tests/support/samples.h"
#include "tests/support/test_domain.h"

namespace lamem::transport {
namespace {

using namespace std::chrono_literals;
using Clock = std::chrono::steady_clock;

void SetIntraprocess(bool on) {
  eprosima::fastrtps::LibrarySettingsAttributes a;
  a.intraprocess_delivery = on ? eprosima::fastrtps::INTRAPROCESS_FULL : eprosima::fastrtps::INTRAPROCESS_OFF;
  eprosima::fastrtps::xmlparser::XMLProfileManager::library_settings(a);
}
const bool kIntraprocessOff = (SetIntraprocess(false), true);

Options TestOptions(std::vector<std::string> partitions = {}, bool shm = false) {
  Options o;
  o.vendor = Vendor::kFastDds;
  o.domain_id = testing::ClaimTestDomain();
  o.loopback_only = true;
  o.shared_memory = shm;
  o.partitions = std::move(partitions);
  return o;
}

// Collects samples a reader callback delivers; waits with a timeout.
template <class T>
class Inbox {
 public:
  std::function<void(T&&)> Sink() {
    return [this](T&& m) {
      std::lock_guard<std::mutex> l(mu_);
      got_.push_back(std::move(m));
      cv_.notify_all();
    };
  }
  bool WaitFor(size_t n, std::chrono::milliseconds timeout) {
    std::unique_lock<std::mutex> l(mu_);
    return cv_.wait_for(l, timeout, [&] { return got_.size() >= n; });
  }
  std::vector<T> Take() {
    std::lock_guard<std::mutex> l(mu_);
    return std::move(got_);
  }
  size_t Size() {
    std::lock_guard<std::mutex> l(mu_);
    return got_.size();
  }

 private:
  std::mutex mu_;
  std::condition_variable cv_;
  std::vector<T> got_;
};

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

// ---- every message type round-trips field for field -------------------------

template <class T>
class FastDdsTypeTest : public FastDdsTest {};
using AllTypes = ::testing::Types<msg::Observation, msg::EncodedObservation, msg::MemoryTokens, msg::ActionTokens,
                                  msg::ActionChunk, msg::EpisodeControl, msg::ServiceError, msg::VaultState,
                                  msg::Heartbeat>;
TYPED_TEST_SUITE(FastDdsTypeTest, AllTypes);

TYPED_TEST(FastDdsTypeTest, RoundTripsEveryField) {
  using T = TypeParam;
  const std::string topic = std::string("test/roundtrip/") + ShortTypeName(KindOf<T>::value);
  Inbox<T> inbox;
  auto r = this->sub_->template CreateReader<T>(topic, Qos::kStream, inbox.Sink());
  auto w = this->pub_->template CreateWriter<T>(topic, Qos::kStream);
  WaitMatched(*w, *r);
  std::vector<T> sent;
  for (uint64_t seed = 1; seed <= 3; ++seed) {
    sent.push_back(testing::MakeSample<T>(seed * 7919, 4096));
    ASSERT_TRUE(w->Write(sent.back()));
  }
  ASSERT_TRUE(inbox.WaitFor(sent.size(), 5s)) << "got " << inbox.Size();
  auto got = inbox.Take();
  ASSERT_EQ(got.size(), sent.size());
  for (size_t i = 0; i < sent.size(); ++i) EXPECT_TRUE(got[i] == sent[i]) << "sample " << i << " differs";
  // A different sample must compare unequal (guards against a vacuous ==).
  EXPECT_FALSE(got[0] == sent[1]);
}

// The robot's state, the state token and every ActionChunk.representation
// code (an unknown one too: it travels raw, the receiver rejects it).
TEST_F(FastDdsTest, StateAndRepresentationRoundTrip) {
  Inbox<msg::Observation> obs_in;
  auto ro = sub_->CreateReader<msg::Observation>("test/state/obs", Qos::kStream, obs_in.Sink());
  auto wo = pub_->CreateWriter<msg::Observation>("test/state/obs", Qos::kStream);
  Inbox<msg::EncodedObservation> enc_in;
  auto re = sub_->CreateReader<msg::EncodedObservation>("test/state/enc", Qos::kStream, enc_in.Sink());
  auto we = pub_->CreateWriter<msg::EncodedObservation>("test/state/enc", Qos::kStream);
  Inbox<msg::ActionChunk> chunk_in;
  auto rc = sub_->CreateReader<msg::ActionChunk>("test/state/chunk", Qos::kStream, chunk_in.Sink());
  auto wc = pub_->CreateWriter<msg::ActionChunk>("test/state/chunk", Qos::kStream);
  WaitMatched(*wo, *ro);
  WaitMatched(*we, *re);
  WaitMatched(*wc, *rc);
  msg::Observation o = testing::MakeSample<msg::Observation>(3, 64);
  o.state = {0.125f, -0.25f, 0.0625f, 0.056f};
  ASSERT_TRUE(wo->Write(o));
  msg::EncodedObservation e = testing::MakeSample<msg::EncodedObservation>(5, 64);
  e.state_tokens = testing::MakeTensor(9, 1, 16);
  ASSERT_TRUE(we->Write(e));
  const uint8_t codes[] = {0, 1, 200};
  for (uint8_t code : codes) {
    msg::ActionChunk c = testing::MakeSample<msg::ActionChunk>(7, 448);
    c.step = code;
    c.representation = code;
    ASSERT_TRUE(wc->Write(c));
  }
  ASSERT_TRUE(obs_in.WaitFor(1, 5s));
  ASSERT_TRUE(enc_in.WaitFor(1, 5s));
  ASSERT_TRUE(chunk_in.WaitFor(3, 5s));
  const auto got_o = obs_in.Take();
  EXPECT_EQ(got_o.front().state, o.state);
  EXPECT_TRUE(got_o.front() == o);
  const auto got_e = enc_in.Take();
  EXPECT_TRUE(got_e.front().state_tokens == e.state_tokens);
  EXPECT_TRUE(got_e.front() == e);
  const auto got_c = chunk_in.Take();
  for (size_t i = 0; i < 3; ++i) {
    EXPECT_EQ(got_c[i].representation, codes[i]);
    EXPECT_EQ(got_c[i].step, codes[i]);
  }
}

// ---- tensor payload sizes ------------------------------------------------------

class FastDdsTensorTest : public FastDdsTest, public ::testing::WithParamInterface<uint32_t> {};

TEST_P(FastDdsTensorTest, PayloadIsByteIdentical) {
  const uint32_t bytes = GetParam();
  const std::string topic = "test/tensor/" + std::to_string(bytes);
  Inbox<msg::ActionChunk> inbox;
  auto r = sub_->CreateReader<msg::ActionChunk>(topic, Qos::kStream, inbox.Sink());
  auto w = pub_->CreateWriter<msg::ActionChunk>(topic, Qos::kStream);
  WaitMatched(*w, *r);
  msg::ActionChunk c;
  c.episode_id = 42;
  c.step = 7;
  c.stamp_ns = 123456789;
  c.actions = testing::MakeTensor(bytes, bytes / 64, 16);  // [bytes/64 x 16] f32 = `bytes` bytes
  ASSERT_EQ(c.actions.data.size(), bytes);
  ASSERT_TRUE(w->Write(c));
  ASSERT_TRUE(inbox.WaitFor(1, 10s));
  auto got = inbox.Take();
  ASSERT_EQ(got.size(), 1u);
  EXPECT_EQ(got[0].actions.shape, c.actions.shape);
  EXPECT_EQ(got[0].actions.data.size(), bytes);
  EXPECT_TRUE(got[0].actions.data == c.actions.data);
  EXPECT_TRUE(got[0] == c);
}
INSTANTIATE_TEST_SUITE_P(Sizes, FastDdsTensorTest, ::testing::Values(0u, 4096u, 1u << 20, 8u << 20));

// ---- keyed instances and durability --------------------------------------------

TEST_F(FastDdsTest, StateLateJoinerGetsLatestOfEachKey) {
  const std::string topic = "test/state/late";
  auto w = pub_->CreateWriter<msg::VaultState>(topic, Qos::kState);
  // 12 keys: more than Fast DDS's default max_instances (10).
  constexpr int kKeys = 12;
  for (int ep = 1; ep <= kKeys; ++ep) {
    for (int step = 1; step <= 3; ++step) {
      auto v = testing::MakeSample<msg::VaultState>(ep * 100 + step, 0);
      v.episode_id = ep;
      v.last_step = step;
      ASSERT_TRUE(w->Write(v)) << "ep " << ep << " step " << step;
    }
  }
  Inbox<msg::VaultState> inbox;
  auto r = sub_->CreateReader<msg::VaultState>(topic, Qos::kState, inbox.Sink());
  ASSERT_TRUE(inbox.WaitFor(kKeys, 10s)) << "got " << inbox.Size();
  std::this_thread::sleep_for(300ms);  // anything beyond one per key would show up now
  auto got = inbox.Take();
  ASSERT_EQ(got.size(), static_cast<size_t>(kKeys));
  std::vector<int64_t> eps;
  for (const auto& v : got) {
    eps.push_back(v.episode_id);
    EXPECT_EQ(v.last_step, 3) << "episode " << v.episode_id << " delivered a stale sample";
    auto want = testing::MakeSample<msg::VaultState>(v.episode_id * 100 + 3, 0);
    want.episode_id = v.episode_id;
    want.last_step = 3;
    EXPECT_TRUE(v == want);
  }
  std::sort(eps.begin(), eps.end());
  for (int i = 0; i < kKeys; ++i) EXPECT_EQ(eps[i], i + 1);
}

TEST_F(FastDdsTest, ControlLateJoinerGetsHistoryInOrder) {
  const std::string topic = "test/control/late";
  auto w = pub_->CreateWriter<msg::EpisodeControl>(topic, Qos::kControl);
  for (uint8_t cmd = 0; cmd < 3; ++cmd) {
    auto c = testing::MakeSample<msg::EpisodeControl>(cmd + 1, 0);
    c.episode_id = 5;
    c.command = cmd;
    ASSERT_TRUE(w->Write(c));
  }
  Inbox<msg::EpisodeControl> inbox;
  auto r = sub_->CreateReader<msg::EpisodeControl>(topic, Qos::kControl, inbox.Sink());
  ASSERT_TRUE(inbox.WaitFor(3, 10s)) << "got " << inbox.Size();
  auto got = inbox.Take();
  ASSERT_EQ(got.size(), 3u);
  for (uint8_t i = 0; i < 3; ++i) EXPECT_EQ(got[i].command, i);
}

TEST_F(FastDdsTest, StreamDoesNotReplayToLateJoiner) {
  const std::string topic = "test/stream/volatile";
  auto w = pub_->CreateWriter<msg::ActionChunk>(topic, Qos::kStream);
  ASSERT_TRUE(w->Write(testing::MakeSample<msg::ActionChunk>(1, 64)));
  Inbox<msg::ActionChunk> inbox;
  auto r = sub_->CreateReader<msg::ActionChunk>(topic, Qos::kStream, inbox.Sink());
  WaitMatched(*w, *r);
  std::this_thread::sleep_for(200ms);
  EXPECT_EQ(inbox.Size(), 0u) << "a volatile writer replayed history";
}

// ---- concurrency, partitions, error handling ----------------------------------

TEST_F(FastDdsTest, ConcurrentWritesOfManyKeysAllArrive) {
  const std::string topic = "test/concurrent";
  Inbox<msg::ServiceError> inbox;
  auto r = sub_->CreateReader<msg::ServiceError>(topic, Qos::kStream, inbox.Sink());
  auto w = pub_->CreateWriter<msg::ServiceError>(topic, Qos::kStream);
  WaitMatched(*w, *r);
  constexpr int kThreads = 4, kPerThread = 50;
  std::atomic<int> failures{0};
  std::vector<std::thread> ts;
  for (int t = 0; t < kThreads; ++t) {
    ts.emplace_back([&, t] {
      for (int i = 0; i < kPerThread; ++i) {
        auto e = testing::MakeSample<msg::ServiceError>(t * 1000 + i, 0);
        e.episode_id = t * 1000 + i;  // one key per sample: keep-last never overwrites
        if (!w->Write(e)) ++failures;
      }
    });
  }
  for (auto& t : ts) t.join();
  EXPECT_EQ(failures.load(), 0);
  ASSERT_TRUE(inbox.WaitFor(kThreads * kPerThread, 10s)) << "got " << inbox.Size();
  auto got = inbox.Take();
  std::vector<int64_t> eps;
  for (const auto& e : got) {
    auto want = testing::MakeSample<msg::ServiceError>(e.episode_id, 0);
    want.episode_id = e.episode_id;
    EXPECT_TRUE(e == want) << "episode " << e.episode_id;
    eps.push_back(e.episode_id);
  }
  std::sort(eps.begin(), eps.end());
  EXPECT_EQ(std::unique(eps.begin(), eps.end()) - eps.begin(), kThreads * kPerThread);
}

TEST_F(FastDdsTest, PartitionsIsolate) {
  const std::string topic = "test/partitions";
  auto pa = CreateFastDdsParticipant(TestOptions({"a"}));
  auto pb = CreateFastDdsParticipant(TestOptions({"b"}));
  auto pb2 = CreateFastDdsParticipant(TestOptions({"b"}));
  Inbox<msg::Heartbeat> in_a, in_b;
  auto ra = pa->CreateReader<msg::Heartbeat>(topic, Qos::kStream, in_a.Sink());
  auto rb = pb2->CreateReader<msg::Heartbeat>(topic, Qos::kStream, in_b.Sink());
  auto w = pb->CreateWriter<msg::Heartbeat>(topic, Qos::kStream);
  WaitMatched(*w, *rb);  // the positive control: same partition matches
  for (int i = 0; i < 5; ++i) ASSERT_TRUE(w->Write(testing::MakeSample<msg::Heartbeat>(i, 0)));
  ASSERT_TRUE(in_b.WaitFor(5, 5s));
  std::this_thread::sleep_for(200ms);
  EXPECT_EQ(in_a.Size(), 0u) << "partition a received partition b's data";
  EXPECT_EQ(ra->MatchedWriters(), 0);
  EXPECT_EQ(w->MatchedReaders(), 1);
}

TEST_F(FastDdsTest, CallbackExceptionIsContained) {
  const std::string topic = "test/throws";
  std::atomic<int> calls{0};
  Inbox<msg::ActionTokens> inbox;
  auto sink = inbox.Sink();
  auto r = sub_->CreateReader<msg::ActionTokens>(topic, Qos::kStream, [&](msg::ActionTokens&& a) {
    if (calls++ == 0) throw std::runtime_error("deliberate test failure");
    sink(std::move(a));
  });
  auto w = pub_->CreateWriter<msg::ActionTokens>(topic, Qos::kStream);
  WaitMatched(*w, *r);
  for (uint64_t s = 1; s <= 3; ++s) ASSERT_TRUE(w->Write(testing::MakeSample<msg::ActionTokens>(s, 256)));
  ASSERT_TRUE(inbox.WaitFor(2, 5s)) << "samples after the throwing one were lost";
  auto got = inbox.Take();
  EXPECT_EQ(calls.load(), 3);
  EXPECT_TRUE(got[0] == testing::MakeSample<msg::ActionTokens>(2, 256));
}

TEST_F(FastDdsTest, DestroyedReaderNeverCallsBack) {
  const std::string topic = "test/destroy";
  std::atomic<bool> destroyed{false};
  std::atomic<int> calls{0}, late_calls{0};
  auto r = sub_->CreateReader<msg::Heartbeat>(topic, Qos::kStream, [&](msg::Heartbeat&&) {
    ++calls;
    if (destroyed) ++late_calls;
    std::this_thread::sleep_for(1ms);  // widen the window a racing destructor could hit
  });
  auto w = pub_->CreateWriter<msg::Heartbeat>(topic, Qos::kStream);
  WaitMatched(*w, *r);
  std::atomic<bool> stop{false};
  std::thread writer([&] {
    for (uint64_t i = 0; !stop; ++i) {
      w->Write(testing::MakeSample<msg::Heartbeat>(i, 0));
      std::this_thread::sleep_for(200us);
    }
  });
  ASSERT_TRUE(PollUntil([&] { return calls > 20; }, 5s));
  r.reset();
  destroyed = true;
  std::this_thread::sleep_for(100ms);
  stop = true;
  writer.join();
  EXPECT_EQ(late_calls.load(), 0);
}

TEST_F(FastDdsTest, TopicWithTwoTypesIsRejected) {
  auto w = pub_->CreateWriter<msg::Observation>("test/conflict", Qos::kStream);
  EXPECT_THROW(pub_->CreateReader<msg::ActionChunk>("test/conflict", Qos::kStream, [](msg::ActionChunk&&) {}),
               TransportError);
  // The same type on the same topic in one participant is fine.
  Inbox<msg::Observation> inbox;
  auto r = pub_->CreateReader<msg::Observation>("test/conflict", Qos::kStream, inbox.Sink());
  EXPECT_NE(r, nullptr);
}

TEST_F(FastDdsTest, EmptyTopicNameIsAnError) {
  EXPECT_THROW(pub_->CreateWriter<msg::Heartbeat>("", Qos::kState), TransportError);
  EXPECT_THROW(sub_->CreateReader<msg::Heartbeat>("", Qos::kState, [](msg::Heartbeat&&) {}), TransportError);
}

// transport.h asks callers to destroy endpoints first; doing it the other way
// round must still not crash (endpoints keep the DDS participant alive).
TEST_F(FastDdsTest, EndpointsMayOutliveTheirParticipant) {
  auto p = CreateFastDdsParticipant(TestOptions());
  Inbox<msg::Heartbeat> inbox;
  auto r = p->CreateReader<msg::Heartbeat>("test/outlive", Qos::kState, inbox.Sink());
  auto w = p->CreateWriter<msg::Heartbeat>("test/outlive", Qos::kState);
  p.reset();
  EXPECT_TRUE(w->Write(testing::MakeSample<msg::Heartbeat>(1, 0)));
  w.reset();
  r.reset();
}

TEST_F(FastDdsTest, FactoryCreatesFastDds) {
  Options o = TestOptions();
  auto p = Participant::Create(o);
  ASSERT_NE(p, nullptr);
  EXPECT_EQ(p->options().vendor, Vendor::kFastDds);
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
  Inbox<msg::ActionChunk> inbox;
  auto pong_r = a->CreateReader<msg::ActionChunk>(prefix + "/pong", Qos::kStream, inbox.Sink());
  EXPECT_TRUE(ping_w->WaitForReaders(1, 10s) && pong_w->WaitForReaders(1, 10s));
  std::this_thread::sleep_for(200ms);
  msg::ActionChunk c;
  c.actions = testing::MakeTensor(1, bytes / 64, 16);
  std::vector<double> us;
  for (int i = 0; i < iters; ++i) {
    c.step = i;
    auto t0 = Clock::now();
    if (!ping_w->Write(c) || !inbox.WaitFor(1, 5s)) return -1;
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
  SetIntraprocess(true);
  {
    auto a = CreateFastDdsParticipant(TestOptions());
    auto b = CreateFastDdsParticipant(TestOptions());
    Inbox<msg::MemoryTokens> inbox;
    auto r = b->CreateReader<msg::MemoryTokens>("test/intra", Qos::kStream, inbox.Sink());
    auto w = a->CreateWriter<msg::MemoryTokens>("test/intra", Qos::kStream);
    WaitMatched(*w, *r);
    auto m = testing::MakeSample<msg::MemoryTokens>(99, 1 << 20);
    ASSERT_TRUE(w->Write(m));
    ASSERT_TRUE(inbox.WaitFor(1, 5s));
    EXPECT_TRUE(inbox.Take()[0] == m);
  }
  SetIntraprocess(false);
}

}  // namespace
}  // namespace lamem::transport

// The transport's conformance suite: every test runs for each vendor alone
// and for each vendor pair (writer's vendor -> reader's vendor), in one
// process on this test's domain, loopback only. Writer and reader live on
// two participants (Fast DDS's intraprocess shortcut off, so samples cross
// UDP), except in `cyclone_in_one_participant`, which covers Cyclone's
// delivery inside one participant. What only one vendor does (its shared
// memory, its configuration, its error cases) is in fastdds_test.cc and
// cyclone_test.cc; across processes, tests/interop_test.cc.
#include <gtest/gtest.h>

#include <algorithm>
#include <atomic>
#include <chrono>
#include <map>
#include <memory>
#include <stdexcept>
#include <string>
#include <thread>
#include <vector>

#include "common/messages.h"
#include "common/transport/message_types.h"
#include "common/transport/transport.h"
#include "tests/support/collector.h"
#include "tests/support/samples.h"
#include "tests/support/test_domain.h"

namespace lamem::transport {
namespace {

using namespace std::chrono_literals;
using lamem::testing::Collector;
using lamem::testing::MakeSample;

struct Pairing {
  Vendor writer;
  Vendor reader;
  bool one_participant = false;  // the writer's participant reads too
};

std::string Name(const ::testing::TestParamInfo<Pairing>& p) {
  if (p.param.one_participant) return std::string(VendorName(p.param.writer)) + "_in_one_participant";
  return std::string(VendorName(p.param.writer)) + "_to_" + VendorName(p.param.reader);
}

Options TestOptions(Vendor v, std::vector<std::string> partitions = {}) {
  Options o;
  o.vendor = v;
  o.domain_id = lamem::testing::ClaimTestDomain();
  o.loopback_only = true;
  o.partitions = std::move(partitions);
  o.participant_name = std::string("conformance-") + VendorName(v);
  return o;
}

// Sends `sample` until the reader holds one equal to it (every field,
// payload bytes included). Resending covers the documented loss of the
// first samples right after two endpoints match (docs/ARCHITECTURE.md).
template <class T>
::testing::AssertionResult Deliver(Writer<T>& w, Collector<T>& c, const T& sample,
                                   std::chrono::milliseconds timeout = 15s) {
  const auto deadline = std::chrono::steady_clock::now() + timeout;
  while (std::chrono::steady_clock::now() < deadline) {
    if (!w.Write(sample)) return ::testing::AssertionFailure() << "Write failed";
    if (c.WaitFor([&](const T& m) { return m == sample; }, 1s)) return ::testing::AssertionSuccess();
  }
  return ::testing::AssertionFailure() << "no identical sample within the timeout; got " << c.Size();
}

// Matched both ways, then one sample delivered: after that nothing is lost.
template <class T>
::testing::AssertionResult Connect(Writer<T>& w, Reader<T>& r, Collector<T>& c, const T& primer) {
  if (!w.WaitForReaders(1, 10s)) return ::testing::AssertionFailure() << "writer never matched";
  if (!r.WaitForWriters(1, 10s)) return ::testing::AssertionFailure() << "reader never matched";
  return Deliver(w, c, primer);
}

class Conformance : public ::testing::TestWithParam<Pairing> {
 protected:
  // Participants are shared by the suite (discovery once per vendor and role).
  static void TearDownTestSuite() { participants_.clear(); }
  Participant& W() { return Get(GetParam().writer, 0); }
  Participant& R() { return GetParam().one_participant ? W() : Get(GetParam().reader, 1); }
  std::string Topic(const std::string& what) const { return "test/" + Name({GetParam(), 0}) + "/" + what; }

 private:
  static Participant& Get(Vendor v, int role) {
    auto& p = participants_[{v, role}];
    if (!p) p = Participant::Create(TestOptions(v));
    return *p;
  }
  static std::map<std::pair<Vendor, int>, std::unique_ptr<Participant>> participants_;
};
std::map<std::pair<Vendor, int>, std::unique_ptr<Participant>> Conformance::participants_;

// ---- every message type, field for field -------------------------------------

TEST_P(Conformance, EveryTypeRoundTripsEveryField) {
  int n = 0;
  ForEachMessageType([&](auto tag) {
    using T = typename decltype(tag)::type;
    const std::string topic = Topic(std::string("type/") + ShortTypeName(KindOf<T>::value));
    Collector<T> got;
    auto r = R().CreateReader<T>(topic, Qos::kStream, got.Callback());
    auto w = W().CreateWriter<T>(topic, Qos::kStream);
    ASSERT_TRUE(Connect(*w, *r, got, MakeSample<T>(999, 16))) << topic;
    // From empty payloads to 8 MB ones, and the default-constructed message
    // (null / zero-length buffers, empty strings).
    for (size_t bytes : {size_t{0}, size_t{4} << 10, size_t{1} << 20, size_t{8} << 20}) {
      EXPECT_TRUE(Deliver(*w, got, MakeSample<T>(1000 + n++, bytes))) << topic << " payload " << bytes;
    }
    EXPECT_TRUE(Deliver(*w, got, T{})) << topic << " default-constructed";
    // Two different samples compare unequal (guards against a vacuous ==).
    EXPECT_FALSE(MakeSample<T>(1, 64) == MakeSample<T>(2, 64)) << topic;
  });
  EXPECT_EQ(n, 10 * 4);  // one per message type of idl/lamem.idl
}

// The robot's state, the state token and every ActionChunk.representation
// code (an unknown one too: it travels raw, the receiver rejects it).
TEST_P(Conformance, StateAndRepresentationRoundTrip) {
  Collector<msg::Observation> obs_in;
  auto ro = R().CreateReader<msg::Observation>(Topic("state/obs"), Qos::kStream, obs_in.Callback());
  auto wo = W().CreateWriter<msg::Observation>(Topic("state/obs"), Qos::kStream);
  msg::Observation o = MakeSample<msg::Observation>(3, 64);
  o.state = {0.125f, -0.25f, 0.0625f, 0.056f};
  ASSERT_TRUE(Connect(*wo, *ro, obs_in, o));
  EXPECT_EQ(obs_in.Items().front().state, o.state);

  Collector<msg::EncodedObservation> enc_in;
  auto re = R().CreateReader<msg::EncodedObservation>(Topic("state/enc"), Qos::kStream, enc_in.Callback());
  auto we = W().CreateWriter<msg::EncodedObservation>(Topic("state/enc"), Qos::kStream);
  msg::EncodedObservation e = MakeSample<msg::EncodedObservation>(5, 64);
  e.state_tokens = lamem::testing::MakeTensor(9, 1, 16);
  ASSERT_TRUE(Connect(*we, *re, enc_in, e));
  EXPECT_TRUE(enc_in.Items().front().state_tokens == e.state_tokens);

  Collector<msg::ActionChunk> chunk_in;
  auto rc = R().CreateReader<msg::ActionChunk>(Topic("state/chunk"), Qos::kStream, chunk_in.Callback());
  auto wc = W().CreateWriter<msg::ActionChunk>(Topic("state/chunk"), Qos::kStream);
  ASSERT_TRUE(Connect(*wc, *rc, chunk_in, MakeSample<msg::ActionChunk>(6, 448)));
  for (uint8_t code : {uint8_t{0}, uint8_t{1}, uint8_t{200}}) {
    msg::ActionChunk c = MakeSample<msg::ActionChunk>(7, 448);
    c.step = code;
    c.representation = code;
    ASSERT_TRUE(wc->Write(c));
    msg::ActionChunk back;
    ASSERT_TRUE(chunk_in.WaitFor([&](const msg::ActionChunk& m) { return m.step == code; }, 5s, &back));
    EXPECT_EQ(back.representation, code);
    EXPECT_TRUE(back == c);
  }
}

// Tensor bytes survive exactly at every size, f32 and u8.
TEST_P(Conformance, TensorPayloadsAreByteIdentical) {
  Collector<msg::ActionTokens> got;
  auto r = R().CreateReader<msg::ActionTokens>(Topic("tensor"), Qos::kStream, got.Callback());
  auto w = W().CreateWriter<msg::ActionTokens>(Topic("tensor"), Qos::kStream);
  ASSERT_TRUE(Connect(*w, *r, got, MakeSample<msg::ActionTokens>(1, 64)));
  int step = 100;
  for (uint32_t bytes : {0u, 4096u, 1u << 20, 8u << 20}) {
    msg::ActionTokens f = MakeSample<msg::ActionTokens>(2, 0);
    f.step = step++;
    f.action_tokens = lamem::testing::MakeTensor(bytes, bytes / 64, 16);  // [bytes/64 x 16] f32: `bytes` bytes
    msg::ActionTokens u = f;
    u.step = step++;
    u.action_tokens.dtype = DType::kU8;
    u.action_tokens.shape = {bytes / 64, 64};
    u.action_tokens.data.resize(bytes);
    for (size_t i = 0; i < bytes; ++i) u.action_tokens.data[i] = static_cast<uint8_t>((i * 2654435761u) >> 13);
    // Resent until an identical sample arrives (as every test of large
    // payloads across vendors: a loaded host can drop fragments of one).
    for (const msg::ActionTokens* m : {&f, &u}) {
      ASSERT_TRUE(Deliver(*w, got, *m)) << bytes << " bytes";
      msg::ActionTokens back;
      ASSERT_TRUE(got.WaitFor([&](const msg::ActionTokens& a) { return a.step == m->step; }, 1s, &back));
      EXPECT_EQ(back.action_tokens.shape, m->action_tokens.shape);
      EXPECT_TRUE(back.action_tokens.data == m->action_tokens.data) << bytes << " bytes";
    }
  }
}

// ---- keyed instances and durability --------------------------------------------

TEST_P(Conformance, StateLateJoinerGetsLatestOfEachKey) {
  auto w = W().CreateWriter<msg::VaultState>(Topic("late/state"), Qos::kState);
  constexpr int kKeys = 12;  // more than Fast DDS's default max_instances (10)
  auto sample = [](int ep, int step) {
    auto v = MakeSample<msg::VaultState>(ep * 100 + step, 0);
    v.episode_id = ep;
    v.last_step = step;
    return v;
  };
  for (int ep = 1; ep <= kKeys; ++ep)
    for (int step = 1; step <= 3; ++step) ASSERT_TRUE(w->Write(sample(ep, step))) << ep << " " << step;
  Collector<msg::VaultState> got;
  auto r = R().CreateReader<msg::VaultState>(Topic("late/state"), Qos::kState, got.Callback());
  ASSERT_TRUE(got.WaitCount(kKeys, 10s)) << "got " << got.Size();
  std::this_thread::sleep_for(300ms);  // anything beyond one per key would show up now
  auto items = got.Items();
  ASSERT_EQ(items.size(), static_cast<size_t>(kKeys));
  std::vector<int64_t> eps;
  for (const auto& v : items) {
    eps.push_back(v.episode_id);
    EXPECT_TRUE(v == sample(static_cast<int>(v.episode_id), 3)) << "episode " << v.episode_id << ": a stale sample";
  }
  std::sort(eps.begin(), eps.end());
  for (int i = 0; i < kKeys; ++i) EXPECT_EQ(eps[i], i + 1);
}

TEST_P(Conformance, ControlLateJoinerGetsHistoryInOrder) {
  auto w = W().CreateWriter<msg::EpisodeControl>(Topic("late/control"), Qos::kControl);
  for (uint8_t cmd = 0; cmd < 3; ++cmd) {
    auto c = MakeSample<msg::EpisodeControl>(cmd + 1, 0);
    c.episode_id = 5;
    c.command = cmd;
    ASSERT_TRUE(w->Write(c));
  }
  Collector<msg::EpisodeControl> got;
  auto r = R().CreateReader<msg::EpisodeControl>(Topic("late/control"), Qos::kControl, got.Callback());
  ASSERT_TRUE(got.WaitCount(3, 10s)) << "got " << got.Size();
  std::this_thread::sleep_for(200ms);
  auto items = got.Items();
  ASSERT_EQ(items.size(), 3u);
  for (uint8_t i = 0; i < 3; ++i) EXPECT_EQ(items[i].command, i);
}

TEST_P(Conformance, StreamDoesNotReplayToLateJoiner) {
  auto w = W().CreateWriter<msg::ActionChunk>(Topic("late/stream"), Qos::kStream);
  ASSERT_TRUE(w->Write(MakeSample<msg::ActionChunk>(1, 64)));
  Collector<msg::ActionChunk> got;
  auto r = R().CreateReader<msg::ActionChunk>(Topic("late/stream"), Qos::kStream, got.Callback());
  ASSERT_TRUE(w->WaitForReaders(1, 10s));
  ASSERT_TRUE(r->WaitForWriters(1, 10s));
  std::this_thread::sleep_for(300ms);
  EXPECT_EQ(got.Size(), 0u) << "a volatile writer replayed history";
}

// ---- concurrency, partitions, callbacks -------------------------------------------

// Write() is thread-safe: concurrent writers lose nothing (one key per
// sample, so keep-last never replaces an unacknowledged one).
TEST_P(Conformance, ConcurrentWritesOfManyKeysAllArrive) {
  Collector<msg::ServiceError> got;
  auto r = R().CreateReader<msg::ServiceError>(Topic("concurrent"), Qos::kStream, got.Callback());
  auto w = W().CreateWriter<msg::ServiceError>(Topic("concurrent"), Qos::kStream);
  auto primer = MakeSample<msg::ServiceError>(999999, 0);
  primer.episode_id = 999999;
  ASSERT_TRUE(Connect(*w, *r, got, primer));
  constexpr int kThreads = 4, kPerThread = 50;
  std::atomic<int> failures{0};
  std::vector<std::thread> ts;
  for (int t = 0; t < kThreads; ++t) {
    ts.emplace_back([&, t] {
      for (int i = 0; i < kPerThread; ++i) {
        auto e = MakeSample<msg::ServiceError>(t * 1000 + i, 0);
        e.episode_id = t * 1000 + i;
        if (!w->Write(e)) ++failures;
      }
    });
  }
  for (auto& t : ts) t.join();
  EXPECT_EQ(failures.load(), 0);
  auto real = [](const std::vector<msg::ServiceError>& v) {
    std::vector<int64_t> eps;
    for (const auto& e : v) if (e.episode_id != 999999) eps.push_back(e.episode_id);
    return eps;
  };
  ASSERT_TRUE(PollUntil([&] { return real(got.Items()).size() >= kThreads * kPerThread; }, 10s))
      << "got " << real(got.Items()).size();
  for (const auto& e : got.Items()) {
    if (e.episode_id == 999999) continue;
    auto want = MakeSample<msg::ServiceError>(e.episode_id, 0);
    want.episode_id = e.episode_id;
    EXPECT_TRUE(e == want) << "episode " << e.episode_id;
  }
  auto eps = real(got.Items());
  std::sort(eps.begin(), eps.end());
  EXPECT_EQ(std::unique(eps.begin(), eps.end()) - eps.begin(), kThreads * kPerThread);
}

TEST_P(Conformance, PartitionsIsolate) {
  auto wb = Participant::Create(TestOptions(GetParam().writer, {"cell-b"}));
  auto ra = Participant::Create(TestOptions(GetParam().reader, {"cell-a"}));
  auto rb = Participant::Create(TestOptions(GetParam().reader, {"cell-b"}));
  Collector<msg::Heartbeat> in_a, in_b;
  auto r_a = ra->CreateReader<msg::Heartbeat>(Topic("partition"), Qos::kStream, in_a.Callback());
  auto r_b = rb->CreateReader<msg::Heartbeat>(Topic("partition"), Qos::kStream, in_b.Callback());
  auto w = wb->CreateWriter<msg::Heartbeat>(Topic("partition"), Qos::kStream);
  // The positive control: the same partition matches and receives.
  ASSERT_TRUE(Connect(*w, *r_b, in_b, MakeSample<msg::Heartbeat>(3, 0)));
  for (int i = 0; i < 5; ++i) ASSERT_TRUE(w->Write(MakeSample<msg::Heartbeat>(10 + i, 0)));
  ASSERT_TRUE(in_b.WaitFor([](const msg::Heartbeat& h) { return h == MakeSample<msg::Heartbeat>(14, 0); }, 5s));
  std::this_thread::sleep_for(300ms);
  EXPECT_EQ(in_a.Size(), 0u) << "partition a received partition b's data";
  EXPECT_EQ(r_a->MatchedWriters(), 0);
  EXPECT_EQ(w->MatchedReaders(), 1);
}

TEST_P(Conformance, CallbackExceptionIsContained) {
  std::atomic<int> throws{0};
  Collector<msg::ActionTokens> got;
  auto sink = got.Callback();
  auto r = R().CreateReader<msg::ActionTokens>(Topic("throws"), Qos::kStream, [&](msg::ActionTokens&& a) {
    if (a.step == 1) {
      ++throws;
      throw std::runtime_error("deliberate test failure");
    }
    sink(std::move(a));
  });
  auto w = W().CreateWriter<msg::ActionTokens>(Topic("throws"), Qos::kStream);
  auto primer = MakeSample<msg::ActionTokens>(9, 64);
  primer.step = 0;
  ASSERT_TRUE(Connect(*w, *r, got, primer));
  for (int32_t step = 1; step <= 3; ++step) {
    auto a = MakeSample<msg::ActionTokens>(step, 256);
    a.step = step;
    ASSERT_TRUE(w->Write(a));
  }
  ASSERT_TRUE(got.WaitFor([](const msg::ActionTokens& a) { return a.step == 3; }, 5s))
      << "samples after the throwing one were lost";
  EXPECT_EQ(throws.load(), 1);
  msg::ActionTokens two;
  ASSERT_TRUE(got.WaitFor([](const msg::ActionTokens& a) { return a.step == 2; }, 1s, &two));
  auto want = MakeSample<msg::ActionTokens>(2, 256);
  want.step = 2;
  EXPECT_TRUE(two == want);
}

TEST_P(Conformance, DestroyedReaderNeverCallsBack) {
  std::atomic<bool> destroyed{false};
  std::atomic<int> calls{0}, late_calls{0};
  auto r = R().CreateReader<msg::Heartbeat>(Topic("destroy"), Qos::kStream, [&](msg::Heartbeat&&) {
    ++calls;
    std::this_thread::sleep_for(1ms);  // widen the window a racing destructor could hit
    if (destroyed) ++late_calls;
  });
  auto w = W().CreateWriter<msg::Heartbeat>(Topic("destroy"), Qos::kStream);
  ASSERT_TRUE(w->WaitForReaders(1, 10s));
  std::atomic<bool> stop{false};
  std::thread writer([&] {
    for (uint64_t i = 0; !stop; ++i) {
      w->Write(MakeSample<msg::Heartbeat>(i, 0));
      std::this_thread::sleep_for(200us);
    }
  });
  ASSERT_TRUE(PollUntil([&] { return calls > 20; }, 10s));
  r.reset();
  destroyed = true;
  std::this_thread::sleep_for(100ms);
  stop = true;
  writer.join();
  EXPECT_EQ(late_calls.load(), 0);
}

// transport.h asks callers to destroy endpoints first; the other way round
// must not crash either (Fast DDS endpoints keep the DDS participant alive
// and still write; Cyclone's report the write failed and match nothing).
TEST_P(Conformance, EndpointsMayOutliveTheirParticipant) {
  auto p = Participant::Create(TestOptions(GetParam().writer));
  Collector<msg::Heartbeat> got;
  auto r = p->CreateReader<msg::Heartbeat>(Topic("outlive"), Qos::kState, got.Callback());
  auto w = p->CreateWriter<msg::Heartbeat>(Topic("outlive"), Qos::kState);
  p.reset();
  EXPECT_EQ(w->Write(MakeSample<msg::Heartbeat>(1, 0)), GetParam().writer == Vendor::kFastDds);
  if (GetParam().writer == Vendor::kCyclone) {
    EXPECT_EQ(w->MatchedReaders(), 0);
    EXPECT_EQ(r->MatchedWriters(), 0);
  }
  w.reset();
  r.reset();
}

TEST_P(Conformance, FactoryCreatesTheNamedVendor) {
  EXPECT_EQ(W().options().vendor, GetParam().writer);
  EXPECT_EQ(R().options().vendor, GetParam().reader);
}

INSTANTIATE_TEST_SUITE_P(Vendors, Conformance,
                         ::testing::Values(Pairing{Vendor::kFastDds, Vendor::kFastDds},
                                           Pairing{Vendor::kCyclone, Vendor::kCyclone},
                                           Pairing{Vendor::kCyclone, Vendor::kCyclone, true},
                                           Pairing{Vendor::kFastDds, Vendor::kCyclone},
                                           Pairing{Vendor::kCyclone, Vendor::kFastDds}),
                         Name);

}  // namespace
}  // namespace lamem::transport

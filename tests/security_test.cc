// DDS Security end to end: the four services as real processes on this
// test's domain with a keystore made by `lamem-keys create`.
//
// - With security on (Cyclone only, Fast DDS only, mixed) the pipeline gives
//   byte-identical ActionChunks to the in-process path, which the plain
//   pipeline equals too (pipeline_test), for the same inputs and seeds.
// - A participant without credentials discovers no lamem endpoint, reads
//   nothing, and what it writes (a malformed Observation, a NaN ActionChunk
//   for the robot's episode) reaches no one: the robot's episode completes
//   unaffected.
// - Valid identities with the wrong permissions (inspect writing, a robot
//   writing action chunks) are refused; expired and foreign-CA certificates
//   are refused; a secure service without credentials refuses to start.
#include <gtest/gtest.h>

#include <atomic>
#include <cmath>
#include <cstdlib>
#include <cstring>
#include <set>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <thread>

#include "common/transport/discovery.h"
#include "common/transport/topics.h"
#include "common/transport/transport.h"
#include "services/robot/inprocess_policy.h"
#include "services/robot/robot_client.h"
#include "tests/support/collector.h"
#include "tests/support/pipeline_fixture.h"
#include "tests/support/test_domain.h"

namespace lamem {
namespace {

using namespace std::chrono_literals;
using robot::EpisodeResult;
using transport::Vendor;

constexpr int kSteps = 6;

robot::RobotClientConfig ClientConfig() {
  robot::RobotClientConfig c;
  c.step_deadline = 4000ms;
  c.max_retries = 8;
  return c;
}

int Sh(const std::string& cmd) {
  int rc = std::system(cmd.c_str());
  return WIFEXITED(rc) ? WEXITSTATUS(rc) : 128;
}

// lamem-keys as an operator runs it.
std::string Keys() { return BinDir() + "/lamem-keys"; }

// One keystore per test binary (key generation takes seconds): the roles, a
// second robot added with add-robot (the Cyclone-only pipeline's robot), the
// encoder's certificate rotated once (every pipeline uses the new one), and an
// identity whose certificate expired in 2020.
const std::string& Keystore() {
  static const std::string ks = [] {
    std::string d = MakeTempDir("lamem-keystore") + "/ks";
    EXPECT_EQ(Sh(Keys() + " create " + d + " >/dev/null"), 0);
    EXPECT_EQ(Sh(Keys() + " add " + d + " robot_expired --role robot --valid-from 20200101000000Z "
                 "--valid-until 20200102000000Z >/dev/null"),
              0);
    EXPECT_EQ(Sh(Keys() + " add-robot " + d + " arm2 >/dev/null"), 0);
    EXPECT_EQ(Sh(Keys() + " rotate " + d + " encoder >/dev/null"), 0);
    EXPECT_EQ(Sh("! cmp -s " + d + "/identities/encoder/cert-cyclone.pem " + d + "/previous/encoder/cert-cyclone.pem"), 0)
        << "rotate kept the old certificate";
    return d;
  }();
  return ks;
}
// Another deployment's keystore: a CA the pipeline does not trust.
const std::string& ForeignKeystore() {
  static const std::string ks = [] {
    std::string d = MakeTempDir("lamem-keystore-foreign") + "/ks";
    EXPECT_EQ(Sh(Keys() + " create " + d + " >/dev/null"), 0);
    return d;
  }();
  return ks;
}

transport::Options Opts(Vendor v, uint32_t domain, const std::string& identity = "",
                        const std::string& keystore = Keystore()) {
  transport::Options o;
  o.vendor = v;
  o.domain_id = domain;
  o.participant_name = "security-test";
  if (!identity.empty()) {
    o.security_keystore = keystore;
    o.security_identity = identity;
  }
  return o;
}

EpisodeResult Reference(int64_t episode, int64_t seed) {
  static std::map<std::pair<int64_t, int64_t>, EpisodeResult> cache;
  if (auto it = cache.find({episode, seed}); it != cache.end()) return it->second;
  std::unique_ptr<robot::InProcessPolicy> p;
  Status s = robot::InProcessPolicy::Create(testing::TinyCheckpoint(), &p);
  EXPECT_TRUE(s.ok()) << s.ToString();
  EpisodeResult r = robot::RunEpisode(*p, ClientConfig(), episode, static_cast<uint64_t>(seed), seed, kSteps);
  EXPECT_TRUE(r.completed);
  return cache[{episode, seed}] = r;
}

::testing::AssertionResult SameChunks(const EpisodeResult& a, const EpisodeResult& b) {
  if (!a.completed || !b.completed) return ::testing::AssertionFailure() << "incomplete episode";
  if (a.steps.size() != b.steps.size())
    return ::testing::AssertionFailure() << "steps " << a.steps.size() << " vs " << b.steps.size();
  for (size_t i = 0; i < a.steps.size(); ++i)
    if (!(a.steps[i].chunk.actions == b.steps[i].chunk.actions))
      return ::testing::AssertionFailure() << "chunk of step " << i << " differs";
  return ::testing::AssertionSuccess();
}

// Errors other than a step-0 DEADLINE_EXCEEDED. Secure matching takes a
// handshake per pair of participants, so right after the robot sees every
// heartbeat a stage-to-stage pair may still be matching and lose step 0's
// first sample (docs/ARCHITECTURE.md, reliable + volatile); the robot's retry
// bridges it and the chunks stay identical. Anything else (the attacks'
// INVALID_ARGUMENT, NON_FINITE, ...) is reported.
std::string UnexpectedErrors(const EpisodeResult& r) {
  std::string out;
  for (const auto& e : r.errors)
    if (!(e.step == 0 && e.code == static_cast<int32_t>(ErrorCode::kDeadlineExceeded)))
      out += e.stage + " step " + std::to_string(e.step) + " code " + std::to_string(e.code) + ": " + e.message + "\n";
  return out;
}

class Security : public ::testing::Test {
 protected:
  void SetUp() override {
    domain_ = testing::ClaimTestDomain();
    dir_ = MakeTempDir("lamem-security");
    procs_ = std::make_unique<testing::PipelineProcesses>(domain_, testing::TinyCheckpoint(), dir_);
  }
  void StartSecure(const std::string& enc, const std::string& mem, const std::string& rea, const std::string& ae) {
    const std::vector<std::string> sec = {"--security", Keystore()};
    procs_->Start({{"encoder", enc, sec}, {"memory", mem, sec}, {"reasoner", rea, sec}, {"action_expert", ae, sec}});
  }
  // A secure robot client; nullptr (and a failure) when the pipeline never gets ready.
  std::unique_ptr<robot::RobotClient> Robot(Vendor v, const std::string& identity = "robot") {
    participants_.push_back(transport::Participant::Create(Opts(v, domain_, identity)));
    auto c = std::make_unique<robot::RobotClient>(*participants_.back(), ClientConfig());
    if (!c->WaitForPipeline(90s)) {
      ADD_FAILURE() << "pipeline not ready\n" << procs_->Logs();
      return nullptr;
    }
    return c;
  }
  void ExpectSameAsPlain(Vendor client, int64_t episode, const std::string& identity = "robot") {
    auto robot = Robot(client, identity);
    ASSERT_NE(robot, nullptr);
    EpisodeResult got = robot->RunEpisode(episode, 5, 5, kSteps);
    EXPECT_TRUE(SameChunks(got, Reference(episode, 5))) << procs_->Logs();
    EXPECT_EQ(UnexpectedErrors(got), "") << procs_->Logs();
  }

  uint32_t domain_ = 0;
  std::string dir_;
  std::vector<std::unique_ptr<transport::Participant>> participants_;
  std::unique_ptr<testing::PipelineProcesses> procs_;
};

TEST_F(Security, CycloneOnlyPipelineEqualsPlain) {
  StartSecure("cyclone", "cyclone", "cyclone", "cyclone");
  ExpectSameAsPlain(Vendor::kCyclone, 301, "arm2");
}

TEST_F(Security, FastDdsOnlyPipelineEqualsPlain) {
  StartSecure("fastdds", "fastdds", "fastdds", "fastdds");
  ExpectSameAsPlain(Vendor::kFastDds, 302);
}

TEST_F(Security, MixedVendorPipelineEqualsPlain) {
  StartSecure("fastdds", "cyclone", "fastdds", "cyclone");
  ExpectSameAsPlain(Vendor::kFastDds, 303);
}

// A malformed Observation (unless chunks_only) and a NaN ActionChunk for
// `episode`, written again and again from `p` until stop: the attacks of
// issue 28. `writes` counts successful writes, `matched` keeps the most
// readers any attacking writer ever matched.
void Attack(transport::Participant& p, int64_t episode, bool chunks_only, std::atomic<bool>* stop,
            std::atomic<int>* writes, std::atomic<int>* matched) {
  std::unique_ptr<transport::Writer<msg::Observation>> obs;
  std::unique_ptr<transport::Writer<msg::ActionChunk>> chunk;
  try {
    if (!chunks_only) obs = p.CreateWriter<msg::Observation>(topics::kObservation.name, topics::kObservation.qos);
    chunk = p.CreateWriter<msg::ActionChunk>(topics::kActionChunk.name, topics::kActionChunk.qos);
  } catch (const std::exception& e) {
    ADD_FAILURE() << "attacker could not even create its writers: " << e.what();
    return;
  }
  msg::Observation bad;
  bad.episode_id = episode;
  bad.width = 7;  // 7 x 7 RGB claimed, 3 bytes sent
  bad.height = 7;
  bad.image = {1, 2, 3};
  msg::ActionChunk nan;
  nan.episode_id = episode;
  nan.actions = Tensor::Zeros(DType::kF32, {16, 7});
  for (size_t i = 0; i < nan.actions.data.size() / 4; ++i) {
    const float x = std::nanf("");
    std::memcpy(nan.actions.data.data() + 4 * i, &x, 4);
  }
  for (int32_t step = 0; !stop->load(); step = (step + 1) % kSteps) {
    bad.step = nan.step = step;
    bool ok = chunk->Write(nan);
    if (obs) ok = obs->Write(bad) && ok;
    if (ok) writes->fetch_add(1);
    int m = chunk->MatchedReaders() + (obs ? obs->MatchedReaders() : 0);
    for (int cur = matched->load(); m > cur && !matched->compare_exchange_weak(cur, m);) {
    }
    std::this_thread::sleep_for(5ms);
  }
}

// Insiders: valid identities (inspect, the second robot arm2) with forged
// permissions. A keystore copy with a permissions CA of the attacker's own
// (permissions_ca.pem), the genuine governance re-signed by it, and for both
// identities permissions to publish every lamem topic signed by it: the
// attacker's own stack accepts that and creates any writer; the services
// check the permissions against the deployment's CA.
std::string ForgedKeystore(const std::string& dir) {
  namespace fs = std::filesystem;
  const std::string ks = dir + "/forged-ks";
  fs::copy(Keystore(), ks, fs::copy_options::recursive);
  const std::string sign = "openssl smime -sign -text -signer " + ks + "/permissions_ca.pem -inkey " + ks + "/evil.key";
  EXPECT_EQ(Sh("openssl genpkey -algorithm EC -pkeyopt ec_paramgen_curve:prime256v1 -out " + ks + "/evil.key 2>/dev/null"
               " && openssl req -x509 -new -key " + ks + "/evil.key -subj /CN=lamem-ca -days 30 -out " + ks +
               "/permissions_ca.pem && " + sign + " -in " + ks + "/governance.xml -out " + ks + "/governance.p7s"),
            0);
  for (const char* id : {"inspect", "arm2"}) {
    const std::string p = ks + "/identities/" + id + "/permissions";
    // Every <subscribe> block becomes a publish block for lamem/* (any partition).
    EXPECT_EQ(Sh("sed -i 's|<subscribe>|<publish>|; s|</subscribe>|</publish>|; s|<topic>lamem/[^<]*</topic>|<topic>lamem/*</topic>|' " +
                 p + ".xml && " + sign + " -in " + p + ".xml -out " + p + ".p7s"),
              0);
  }
  return ks;
}

TEST_F(Security, OutsidersReadNothingAndReachNoService) {
  StartSecure("cyclone", "cyclone", "cyclone", "cyclone");
  auto robot = Robot(Vendor::kFastDds);
  ASSERT_NE(robot, nullptr);

  // Positive control: the inspect identity reads heartbeats, the robot's own
  // observation writer matches the encoder.
  {
    auto inspect = transport::Participant::Create(Opts(Vendor::kFastDds, domain_, "inspect"));
    testing::Collector<msg::Heartbeat> hb;
    auto r = inspect->CreateReader<msg::Heartbeat>(topics::kHeartbeat.name, topics::kHeartbeat.qos, hb.Callback());
    EXPECT_TRUE(hb.WaitCount(1, 10s)) << "the inspect identity should read heartbeats";
  }

  for (Vendor v : {Vendor::kCyclone, Vendor::kFastDds}) {
    SCOPED_TRACE(transport::VendorName(v));
    auto mon = transport::DiscoveryMonitor::Create(Opts(v, domain_));
    auto plain = transport::Participant::Create(Opts(v, domain_));
    testing::Collector<msg::Heartbeat> hb;
    testing::Collector<msg::ActionChunk> chunks;
    auto r1 = plain->CreateReader<msg::Heartbeat>(topics::kHeartbeat.name, topics::kHeartbeat.qos, hb.Callback());
    auto r2 = plain->CreateReader<msg::ActionChunk>(topics::kActionChunk.name, topics::kActionChunk.qos,
                                                   chunks.Callback());
    auto w = plain->CreateWriter<msg::Observation>(topics::kObservation.name, topics::kObservation.qos);
    // Heartbeats are transient-local and sent every second: a matched reader gets one at once.
    EXPECT_FALSE(hb.WaitCount(1, 3s)) << "an uncredentialed reader received a heartbeat";
    EXPECT_EQ(w->MatchedReaders(), 0);
    EXPECT_EQ(r1->MatchedWriters(), 0);
    // The plain monitor sees this test's own plain endpoints, and none of the pipeline's.
    const transport::DiscoverySnapshot snap = mon->Snapshot();
    std::set<std::string> own;
    for (const auto& p : snap.participants)
      if (p.name == "security-test") own.insert(p.guid_prefix);
    EXPECT_FALSE(own.empty()) << "the plain monitor did not even see its plain neighbour";
    int lamem_endpoints = 0;
    for (const auto& e : snap.endpoints)
      if (e.topic.rfind("lamem/", 0) == 0 && !own.count(e.participant_prefix)) ++lamem_endpoints;
    EXPECT_EQ(lamem_endpoints, 0) << "an uncredentialed monitor discovered secure lamem endpoints";
    EXPECT_EQ(chunks.Size(), 0u);
  }

  // The attacks during a whole episode: from plain participants of both
  // vendors, and from insiders with valid identities and forged permissions
  // (Fast DDS: Cyclone allows one identity per process and domain, and this
  // process has plain Cyclone participants): inspect writing observations and
  // chunks, a second robot writing chunks.
  const int64_t episode = 304;
  const std::string insider = ForgedKeystore(dir_);
  std::atomic<bool> stop{false};
  std::atomic<int> writes{0}, outsider_matched{0}, insider_writes{0}, insider_matched{0};
  std::vector<std::unique_ptr<transport::Participant>> attackers;
  std::vector<std::thread> threads;
  for (Vendor v : {Vendor::kCyclone, Vendor::kFastDds}) {
    attackers.push_back(transport::Participant::Create(Opts(v, domain_)));
    threads.emplace_back(Attack, std::ref(*attackers.back()), episode, false, &stop, &writes, &outsider_matched);
  }
  attackers.push_back(transport::Participant::Create(Opts(Vendor::kFastDds, domain_, "inspect", insider)));
  threads.emplace_back(Attack, std::ref(*attackers.back()), episode, false, &stop, &insider_writes, &insider_matched);
  attackers.push_back(transport::Participant::Create(Opts(Vendor::kFastDds, domain_, "arm2", insider)));
  threads.emplace_back(Attack, std::ref(*attackers.back()), episode, true, &stop, &insider_writes, &insider_matched);
  std::this_thread::sleep_for(2s);  // time to match, were they allowed to
  EpisodeResult got = robot->RunEpisode(episode, 5, 5, kSteps);
  stop = true;
  for (auto& t : threads) t.join();
  EXPECT_GT(writes.load(), 10) << "the outsiders did not write";
  EXPECT_GT(insider_writes.load(), 10) << "the insiders did not write";
  EXPECT_EQ(outsider_matched.load(), 0) << "an outsider's writer matched a reader";
  EXPECT_EQ(insider_matched.load(), 0) << "an insider's unauthorised writer matched a reader";
  EXPECT_TRUE(SameChunks(got, Reference(episode, 5))) << procs_->Logs();
  EXPECT_EQ(UnexpectedErrors(got), "") << "an attacker's sample reached a service\n" << procs_->Logs();
  // Every service refused the insiders' forged permissions itself (Cyclone's line for it).
  for (const char* name : {"encoder", "memory", "reasoner", "action_expert"})
    EXPECT_NE(procs_->Get(name)->ReadLog().find("Could not get remote participant"), std::string::npos)
        << name << " did not refuse the forged permissions\n" << procs_->Get(name)->ReadLog();
}

TEST_F(Security, WrongPermissionsExpiredAndForeignCertificatesAreRefused) {
  for (Vendor v : {Vendor::kCyclone, Vendor::kFastDds}) {
    SCOPED_TRACE(transport::VendorName(v));
    {  // inspect reads but never writes.
      auto inspect = transport::Participant::Create(Opts(v, domain_, "inspect"));
      EXPECT_THROW(inspect->CreateWriter<msg::Observation>(topics::kObservation.name, topics::kObservation.qos),
                   transport::TransportError);
      EXPECT_THROW(inspect->CreateWriter<msg::EpisodeControl>(topics::kEpisodeControl.name,
                                                              topics::kEpisodeControl.qos),
                   transport::TransportError);
      EXPECT_NO_THROW(inspect->CreateReader<msg::ActionChunk>(topics::kActionChunk.name, topics::kActionChunk.qos,
                                                              [](msg::ActionChunk&&) {}));
    }
    {  // Only the action expert publishes action chunks, only the reasoner action tokens.
      auto robot = transport::Participant::Create(Opts(v, domain_, "robot"));
      EXPECT_THROW(robot->CreateWriter<msg::ActionChunk>(topics::kActionChunk.name, topics::kActionChunk.qos),
                   transport::TransportError);
      EXPECT_THROW(robot->CreateWriter<msg::ActionTokens>(topics::kActionTokens.name, topics::kActionTokens.qos),
                   transport::TransportError);
      EXPECT_NO_THROW(robot->CreateWriter<msg::Observation>(topics::kObservation.name, topics::kObservation.qos));
      if (v == Vendor::kCyclone) {
        // Cyclone 0.10 would hand a second identity on this domain the robot's permissions: refused.
        EXPECT_THROW(transport::Participant::Create(Opts(v, domain_, "inspect")), transport::TransportError);
        EXPECT_THROW(transport::Participant::Create(Opts(v, domain_)), transport::TransportError);
      }
    }
    // A certificate that expired in 2020.
    EXPECT_THROW(transport::Participant::Create(Opts(v, domain_, "robot_expired")), transport::TransportError);
  }

  // A robot of another deployment (a CA the pipeline does not trust) never
  // sees the pipeline, and its observations reach no encoder.
  StartSecure("cyclone", "fastdds", "cyclone", "fastdds");
  auto own = Robot(Vendor::kFastDds);  // positive control: the pipeline is up for its own robot
  ASSERT_NE(own, nullptr);
  for (Vendor v : {Vendor::kCyclone, Vendor::kFastDds}) {
    SCOPED_TRACE(transport::VendorName(v));
    auto foreign = transport::Participant::Create(Opts(v, domain_, "robot", ForeignKeystore()));
    robot::RobotClient client(*foreign, ClientConfig());
    EXPECT_FALSE(client.WaitForPipeline(4s)) << "a foreign-CA robot saw the pipeline";
    auto w = foreign->CreateWriter<msg::Observation>(topics::kObservation.name, topics::kObservation.qos);
    EXPECT_FALSE(w->WaitForReaders(1, 1s)) << "a foreign-CA writer matched a service";
  }
}

// The defect the per-vendor certificates work around (tools/lamem-keys,
// vendor_cn): when Fast DDS 2.9 starts the handshake (its GUID is the
// smaller) it proposes DH+MODP-2048-256, whose key Cyclone 0.10 cannot decode,
// and the two never match. Swapping the two certificates of one identity
// makes Fast DDS start. If this test fails, the installed versions fixed the
// defect and the workaround may go.
TEST_F(Security, FastDdsStartedHandshakeWithCycloneFails) {
  namespace fs = std::filesystem;
  const std::string swapped = dir_ + "/swapped-ks";
  fs::copy(Keystore(), swapped, fs::copy_options::recursive);
  const std::string id = swapped + "/identities/bench/";
  fs::rename(id + "cert-cyclone.pem", id + "tmp.pem");
  fs::rename(id + "cert-fastdds.pem", id + "cert-cyclone.pem");
  fs::rename(id + "tmp.pem", id + "cert-fastdds.pem");
  auto matches = [&](const std::string& ks, const std::string& topic) {
    auto fast = transport::Participant::Create(Opts(Vendor::kFastDds, domain_, "bench", ks));
    auto cyc = transport::Participant::Create(Opts(Vendor::kCyclone, domain_, "bench", ks));
    auto r = cyc->CreateReader<msg::ActionTokens>(topic, transport::Qos::kStream, [](msg::ActionTokens&&) {});
    auto w = fast->CreateWriter<msg::ActionTokens>(topic, transport::Qos::kStream);
    return w->WaitForReaders(1, 8s);
  };
  EXPECT_TRUE(matches(Keystore(), "lamem/bench/handshake_ok")) << "the keystore as made should match";
  EXPECT_FALSE(matches(swapped, "lamem/bench/handshake_swapped")) << "Fast DDS-started handshake matched";
}

// The tools pass the keystore on: lamem-launch to every process it starts
// (each then authenticates as its own role), lamem-inspect to its reader.
TEST_F(Security, LaunchAndInspectCarryTheKeystore) {
  {
    ChildProcess launch({"lamem-launch", "--checkpoint", testing::TinyCheckpoint(), "--episodes", "1", "--steps", "5",
                         "--domain", std::to_string(domain_), "--security", Keystore(), "--vendor-of",
                         "encoder=fastdds", "--run-dir", dir_ + "/launch"},
                        dir_ + "/launch.log");
    ASSERT_EQ(launch.Wait(120s), 0) << launch.ReadLog();
    for (const auto& [log, role] : std::vector<std::pair<std::string, std::string>>{
             {"encoder", "encoder"}, {"memory", "memory"}, {"reasoner", "reasoner"},
             {"action-expert", "action_expert"}, {"sim", "robot"}}) {
      std::ifstream f(dir_ + "/launch/" + log + ".log");
      const std::string text((std::istreambuf_iterator<char>(f)), std::istreambuf_iterator<char>());
      EXPECT_NE(text.find("security=identity:" + role), std::string::npos) << log << ":\n" << text;
    }
  }
  StartSecure("cyclone", "cyclone", "fastdds", "cyclone");
  ASSERT_NE(Robot(Vendor::kFastDds), nullptr);
  // Heartbeats are transient-local and sent every second: a matched reader gets one at once.
  auto inspect = [&](const std::vector<std::string>& extra, const std::string& name) {
    std::vector<std::string> a = {"lamem-inspect", "echo", "lamem/heartbeat", "--domain", std::to_string(domain_),
                                  "--count", "1", "--timeout-s", "5"};
    a.insert(a.end(), extra.begin(), extra.end());
    auto p = std::make_unique<ChildProcess>(a, dir_ + "/" + name + ".log");
    const int rc = p->Wait(60s);  // before ReadLog: argument order is unspecified
    return std::make_pair(rc, p->ReadLog());
  };
  auto secure = inspect({"--security", Keystore()}, "inspect-secure");
  EXPECT_EQ(secure.first, 0) << secure.second;
  EXPECT_NE(secure.second.find("service"), std::string::npos) << secure.second;
  auto plain = inspect({}, "inspect-plain");
  EXPECT_NE(plain.first, 0) << "a plain inspector read a secure heartbeat:\n" << plain.second;
}

// Fail closed: told to be secure without usable credentials, a service exits
// at start with an error naming what is missing.
TEST_F(Security, SecureServiceWithoutCredentialsRefusesToStart) {
  namespace fs = std::filesystem;
  const std::string broken = dir_ + "/broken-ks";
  fs::copy(Keystore(), broken, fs::copy_options::recursive);
  fs::remove(broken + "/identities/encoder/key.pem");
  struct Case {
    std::string vendor;
    std::vector<std::string> args;
    std::string expect;
  };
  const std::vector<Case> cases = {
      {"cyclone", {"--security", dir_ + "/no-such-keystore"}, "is not a directory"},
      {"fastdds", {"--security", broken}, "cannot read the private key"},
      {"cyclone", {"--security", Keystore(), "--identity", "robot_expired"}, "security refused identity"},
      {"fastdds", {"--security", Keystore(), "--identity", "robot_expired"}, "security refused identity"},
  };
  for (size_t i = 0; i < cases.size(); ++i) {
    const auto& c = cases[i];
    SCOPED_TRACE(c.vendor + " " + c.expect);
    std::vector<std::string> argv = {"lamem-encoder", "--checkpoint", testing::TinyCheckpoint(), "--vendor", c.vendor,
                                     "--domain", std::to_string(domain_)};
    argv.insert(argv.end(), c.args.begin(), c.args.end());
    ChildProcess p(argv, dir_ + "/refuse." + std::to_string(i) + ".log");
    const int rc = p.Wait(60s);
    EXPECT_NE(rc, 0) << p.ReadLog();
    EXPECT_NE(rc, -1) << "still running\n" << p.ReadLog();
    EXPECT_NE(p.ReadLog().find(c.expect), std::string::npos) << p.ReadLog();
    EXPECT_NE(p.ReadLog().find("refusing to start"), std::string::npos) << p.ReadLog();
  }
}

}  // namespace
}  // namespace lamem

// End to end: the four services as real processes over a real DDS domain
// (loopback only, a domain of this test's own), driven by the robot client.
//
// The reference for every check is the model library in this process
// (lamem/model.h; InProcessPolicy is it behind the robot's Policy). With the
// same checkpoint, inputs and seeds, the distributed pipeline must give
// byte-identical ActionChunks — on the default checkpoint as embedded,
// across vendors, across a kill -9 of the memory service, across restarts of
// the other stages, with 8 robots at once, and with two memory shards.
#include <gtest/gtest.h>

#include <atomic>
#include <cstring>
#include <csignal>
#include <filesystem>
#include <sys/stat.h>
#include <thread>

#include "common/transport/topics.h"
#include "common/transport/transport.h"
#include "lamem/model.h"
#include "services/memory/memory_service.h"
#include "services/memory/vault_store.h"
#include "services/robot/inprocess_policy.h"
#include "services/robot/robot_client.h"
#include "tests/support/collector.h"
#include "tests/support/pipeline_fixture.h"
#include "tests/support/test_domain.h"

namespace lamem {
namespace {

using namespace std::chrono_literals;
using robot::EpisodeResult;

constexpr int kSteps = 20;  // > vault capacity (16): merges happen

robot::RobotClientConfig ClientConfig() {
  robot::RobotClientConfig c;
  c.step_deadline = 4000ms;
  c.max_retries = 8;
  return c;
}

// One episode of the synthetic scene (scene seed = policy seed) through the
// model in this process, on `checkpoint`.
EpisodeResult InProcess(const std::string& checkpoint, int64_t episode, int64_t seed, int steps) {
  std::unique_ptr<robot::InProcessPolicy> p;
  Status s = robot::InProcessPolicy::Create(checkpoint, &p);
  EXPECT_TRUE(s.ok()) << s.ToString();
  if (!s.ok()) return {};
  EpisodeResult r = robot::RunEpisode(*p, ClientConfig(), episode, static_cast<uint64_t>(seed), seed, steps);
  EXPECT_TRUE(r.completed);
  return r;
}

// The in-process reference on the tiny checkpoint (cached per (episode, seed, steps)).
EpisodeResult Reference(int64_t episode, int64_t seed, int steps = kSteps) {
  static std::map<std::tuple<int64_t, int64_t, int>, EpisodeResult> cache;
  auto key = std::make_tuple(episode, seed, steps);
  if (auto it = cache.find(key); it != cache.end()) return it->second;
  return cache[key] = InProcess(testing::TinyCheckpoint(), episode, seed, steps);
}

::testing::AssertionResult SameChunks(const EpisodeResult& a, const EpisodeResult& b) {
  if (!a.completed || !b.completed) return ::testing::AssertionFailure() << "incomplete episode";
  if (a.steps.size() != b.steps.size()) {
    return ::testing::AssertionFailure() << "steps " << a.steps.size() << " vs " << b.steps.size();
  }
  for (size_t i = 0; i < a.steps.size(); ++i) {
    const Tensor& x = a.steps[i].chunk.actions;
    const Tensor& y = b.steps[i].chunk.actions;
    if (!(x == y)) return ::testing::AssertionFailure() << "chunk of step " << i << " differs";
  }
  return ::testing::AssertionSuccess();
}

class Pipeline : public ::testing::Test {
 protected:
  void SetUp() override {
    domain_ = testing::ClaimTestDomain();
    dir_ = MakeTempDir("lamem-pipeline");
    procs_ = std::make_unique<testing::PipelineProcesses>(domain_, testing::TinyCheckpoint(), dir_);
  }
  std::unique_ptr<robot::RobotClient> Client(const std::string& vendor) {
    transport::Options o;
    o.vendor = transport::ParseVendor(vendor);
    o.domain_id = domain_;
    participants_.push_back(transport::Participant::Create(o));
    auto c = std::make_unique<robot::RobotClient>(*participants_.back(), ClientConfig());
    EXPECT_TRUE(c->WaitForPipeline(90s)) << procs_->Logs();
    return c;
  }
  uint32_t domain_ = 0;
  std::string dir_;
  std::vector<std::unique_ptr<transport::Participant>> participants_;
  std::unique_ptr<testing::PipelineProcesses> procs_;
};

TEST_F(Pipeline, DistributedEqualsInProcess) {
  procs_->Start(testing::PipelineProcesses::AllOn("cyclone"));
  auto client = Client("cyclone");
  EpisodeResult got = client->RunEpisode(101, 7, 7, kSteps);
  EXPECT_TRUE(SameChunks(got, Reference(101, 7))) << procs_->Logs();
  EXPECT_TRUE(got.errors.empty());
}

// The README's embedding, on the default checkpoint (the trained
// tiny-tabletop: state token, absolute targets): the observations the robot
// sent to the four services over DDS, stepped through lamem::Model with the
// same seeds, give the very bytes of every ActionChunk the pipeline sent back.
class Recording : public robot::Policy {
 public:
  explicit Recording(robot::Policy& inner) : inner_(inner) {}
  bool Query(const msg::Observation& obs, robot::StepRecord* out, std::vector<msg::ServiceError>* errors) override {
    sent.push_back(obs);
    return inner_.Query(obs, out, errors);
  }
  void SendControl(int64_t e, msg::EpisodeCommand c, int64_t seed, const std::string& i) override {
    inner_.SendControl(e, c, seed, i);
  }
  std::vector<msg::Observation> sent;

 private:
  robot::Policy& inner_;
};

TEST_F(Pipeline, EmbeddedModelEqualsDistributedOnTheDefaultCheckpoint) {
  const char* src = std::getenv("LAMEM_SOURCE_DIR");
  const std::string ck = std::string(src && *src ? src : ".") + "/checkpoints/tiny-tabletop";
  constexpr int kQueries = 6;
  const std::string dir = MakeTempDir("lamem-pipeline-default");
  robot::EpisodeResult got;
  std::vector<msg::Observation> sent;
  {
    testing::RunningPipeline run(domain_, ck, dir,
                                 {{"encoder", "fastdds", {}}, {"memory", "cyclone", {}}, {"reasoner", "cyclone", {}},
                                  {"action_expert", "fastdds", {}}},
                                 "cyclone", ClientConfig());
    ASSERT_TRUE(run.ready()) << run.procs().Logs();
    Recording rec(run.client());
    got = robot::RunEpisode(rec, ClientConfig(), 110, 14, 14, kQueries);
    ASSERT_TRUE(got.completed) << run.procs().Logs();
    sent = rec.sent;
  }
  std::unique_ptr<Model> model;
  Status s = Model::Load(ck, &model);
  ASSERT_TRUE(s.ok()) << s.ToString();
  std::unique_ptr<Episode> episode;
  ASSERT_TRUE(model->OpenEpisode(110, &episode).ok());
  ASSERT_EQ(got.steps.size(), static_cast<size_t>(kQueries));
  ASSERT_GE(sent.size(), got.steps.size());  // a retry re-sends the same observation
  size_t next = 0;
  for (const robot::StepRecord& step : got.steps) {
    while (sent[next].step != step.step) ++next;  // the step's first (and identical) observation
    const msg::Observation& m = sent[next];
    ASSERT_FALSE(m.state.empty()) << "the default checkpoint reads the robot's state";
    ActionChunk mine;
    s = episode->Step(robot::ToModelObservation(m), m.seed, &mine);
    ASSERT_TRUE(s.ok()) << "step " << step.step << ": " << s.ToString();
    const Tensor& wire = step.chunk.actions;
    ASSERT_EQ(wire.shape, (std::vector<uint32_t>{static_cast<uint32_t>(mine.horizon), static_cast<uint32_t>(mine.dim)}));
    ASSERT_EQ(wire.data.size(), mine.actions.size() * sizeof(float));
    EXPECT_EQ(std::memcmp(wire.data.data(), mine.actions.data(), wire.data.size()), 0) << "step " << step.step;
    EXPECT_EQ(step.chunk.representation, static_cast<uint8_t>(mine.representation));
  }
  if (!::testing::Test::HasFailure()) std::filesystem::remove_all(dir);  // the services' logs; kept on failure
}

// The other memory consumers (docs/MODEL.md "Memory consumers"): for the
// Table-4 ablations (policy_side / raw_retrieval) the memory rows cross the
// wire in ActionTokens (reasoner -> action expert); under weaver_raw the
// retrieved units, k of them as the vaults fill, cross it in MemoryTokens
// and are woven. The distributed pipeline still equals the in-process path,
// and the consumer changes the actions.
void ConsumerEqualsInProcess(MemoryConsumer mode, uint32_t domain, const std::vector<testing::ServiceSpec>& specs,
                             const std::string& client_vendor, int64_t episode) {
  const std::string dir = MakeTempDir(std::string("lamem-pipeline-") + MemoryConsumerName(mode));
  const std::string ck = dir + "/checkpoint";
  Status s = testing::MakeConsumerCheckpoint(mode, ck);
  ASSERT_TRUE(s.ok()) << s.ToString();
  EpisodeResult want = InProcess(ck, episode, 12, kSteps);
  ASSERT_TRUE(want.completed);
  EXPECT_FALSE(SameChunks(want, Reference(episode, 12))) << "the weaver checkpoint gave the same actions";
  {
    testing::RunningPipeline run(domain, ck, dir, specs, client_vendor, ClientConfig());
    ASSERT_TRUE(run.ready()) << run.procs().Logs();
    EpisodeResult got = run.client().RunEpisode(episode, 12, 12, kSteps);
    EXPECT_TRUE(SameChunks(got, want)) << run.procs().Logs();
    // Mixed vendors may lose the first samples after matching (docs/ARCHITECTURE.md): a step-0
    // DEADLINE_EXCEEDED that the robot's retry bridges is not a failure there.
    bool one_vendor = true;
    for (const auto& sp : specs) one_vendor &= sp.vendor == client_vendor;
    if (one_vendor) {
      EXPECT_TRUE(got.errors.empty()) << run.procs().Logs();
    }
  }
  if (!::testing::Test::HasFailure()) std::filesystem::remove_all(dir);  // the 23 MB checkpoint; kept on failure
}

TEST_F(Pipeline, PolicySideMemoryDistributedEqualsInProcess) {
  ConsumerEqualsInProcess(MemoryConsumer::kPolicySide, domain_, testing::PipelineProcesses::AllOn("cyclone"),
                          "cyclone", 106);
}

TEST_F(Pipeline, RawRetrievalDistributedEqualsInProcessAcrossVendors) {
  // Vaults fill up over the first K steps: ActionTokens.memory_* grow from 0 rows; reasoner (Fast DDS) ->
  // action expert (Cyclone DDS) carries them.
  ConsumerEqualsInProcess(MemoryConsumer::kRawRetrieval, domain_,
                          {{"encoder", "fastdds", {}}, {"memory", "cyclone", {}}, {"reasoner", "fastdds", {}},
                           {"action_expert", "cyclone", {}}},
                          "fastdds", 107);
}

TEST_F(Pipeline, WeaverRawDistributedEqualsInProcess) {
  // The vaults fill over the first K steps: MemoryTokens grow from 0 rows to K units per vault.
  ConsumerEqualsInProcess(MemoryConsumer::kWeaverRaw, domain_, testing::PipelineProcesses::AllOn("cyclone"),
                          "cyclone", 108);
}

// A checkpoint that reads the robot's state and writes absolute targets:
// Observation.state crosses the wire to the encoder, s_t in
// EncodedObservation to the reasoner, the representation in ActionChunk back
// to the robot, each through both vendors' codecs; the distributed pipeline
// equals the in-process path, and the state token changes the actions.
TEST_F(Pipeline, StateAndAbsoluteActionsDistributedEqualsInProcess) {
  const std::string dir = MakeTempDir("lamem-pipeline-state");
  const std::string ck = dir + "/checkpoint";
  Status s = testing::MakeStateCheckpoint(true, ck);
  ASSERT_TRUE(s.ok()) << s.ToString();
  constexpr int kStateSteps = 8;
  EpisodeResult want = InProcess(ck, 109, 13, kStateSteps);
  ASSERT_TRUE(want.completed);
  EXPECT_TRUE(want.errors.empty());
  EXPECT_FALSE(SameChunks(want, Reference(109, 13, kStateSteps))) << "the state token changed nothing";
  for (const auto& st : want.steps)
    EXPECT_EQ(st.chunk.representation, static_cast<uint8_t>(msg::ActionRepresentation::kAbsolute));
  {
    testing::RunningPipeline run(domain_, ck, dir,
                                 {{"encoder", "fastdds", {}}, {"memory", "cyclone", {}}, {"reasoner", "cyclone", {}},
                                  {"action_expert", "fastdds", {}}},
                                 "cyclone", ClientConfig());
    ASSERT_TRUE(run.ready()) << run.procs().Logs();
    EpisodeResult got = run.client().RunEpisode(109, 13, 13, kStateSteps);
    EXPECT_TRUE(SameChunks(got, want)) << run.procs().Logs();
    for (const auto& st : got.steps)
      EXPECT_EQ(st.chunk.representation, static_cast<uint8_t>(msg::ActionRepresentation::kAbsolute));
    EXPECT_EQ(got.env_steps, want.env_steps);
  }
  if (!::testing::Test::HasFailure()) std::filesystem::remove_all(dir);  // the 23 MB checkpoint; kept on failure
}

TEST_F(Pipeline, MixedVendorsGiveTheSameActions) {
  procs_->Start({{"encoder", "fastdds", {}}, {"memory", "cyclone", {}}, {"reasoner", "fastdds", {}},
                 {"action_expert", "cyclone", {}}});
  auto client = Client("fastdds");
  EXPECT_TRUE(SameChunks(client->RunEpisode(102, 8, 8, kSteps), Reference(102, 8))) << procs_->Logs();
}

TEST_F(Pipeline, MemoryKill9MidEpisodeLosesNothing) {
  procs_->Start(testing::PipelineProcesses::AllOn("cyclone"));
  auto client = Client("cyclone");
  EpisodeResult got = client->RunEpisode(103, 9, 9, kSteps, [&](int32_t step) {
    if (step == 11) {  // vaults hold steps 0..10; a merge has not happened yet at 16 capacity
      procs_->Kill9("memory");
      procs_->Start(testing::ServiceSpec{"memory", "cyclone", {}});
    }
  });
  EXPECT_TRUE(SameChunks(got, Reference(103, 9))) << procs_->Logs();
  EXPECT_NE(procs_->Get("memory")->ReadLog().find("event=episode_reloaded"), std::string::npos) << procs_->Logs();
}

TEST_F(Pipeline, MemoryKilledBetweenReadAndWriteLosesNothing) {
  // The reasoner is paused before step 11, so the memory serves step 11's read but cannot get its write; the
  // memory is killed and restarted, then the reasoner resumes: the robot gets chunk 11 while no memory process
  // holds step 11's write. The restarted memory asks for it (VaultState) and the reasoner resends it
  // (services/reasoner/unacked_writes.h); the unit of X_11 comes from the stored reply.
  procs_->Start(testing::PipelineProcesses::AllOn("cyclone"));
  auto client = Client("cyclone");
  std::thread chaos;
  EpisodeResult got = client->RunEpisode(105, 11, 11, kSteps, [&](int32_t step) {
    if (step != 11) return;
    procs_->Get("reasoner")->Signal(SIGSTOP);
    chaos = std::thread([&] {
      std::this_thread::sleep_for(800ms);  // step 11's read is served meanwhile (it takes milliseconds)
      procs_->Kill9("memory");
      procs_->Start(testing::ServiceSpec{"memory", "cyclone", {}});
      procs_->Get("reasoner")->Signal(SIGCONT);
    });
  });
  if (chaos.joinable()) chaos.join();
  EXPECT_TRUE(SameChunks(got, Reference(105, 11))) << procs_->Logs();
  const std::string memory_log = procs_->Get("memory")->ReadLog();
  EXPECT_NE(memory_log.find("event=episode_reloaded"), std::string::npos) << procs_->Logs();
  EXPECT_NE(memory_log.find("event=write_recovered"), std::string::npos) << procs_->Logs();
  EXPECT_NE(procs_->Get("reasoner")->ReadLog().find("event=write_resent"), std::string::npos) << procs_->Logs();
}

TEST_F(Pipeline, OtherStagesRestartAndTheEpisodeContinues) {
  procs_->Start(testing::PipelineProcesses::AllOn("fastdds"));
  auto client = Client("fastdds");
  EpisodeResult got = client->RunEpisode(104, 10, 10, kSteps, [&](int32_t step) {
    const char* victim = step == 4 ? "encoder" : step == 9 ? "reasoner" : step == 14 ? "action_expert" : nullptr;
    if (!victim) return;
    procs_->Kill9(victim);
    // Down for a moment: the robot's retries bridge the gap.
    std::thread([this, v = std::string(victim)] {
      std::this_thread::sleep_for(1s);
      procs_->Start(testing::ServiceSpec{v, "fastdds", {}});
    }).detach();
  });
  std::this_thread::sleep_for(1500ms);  // let the last restart thread finish before teardown
  EXPECT_TRUE(SameChunks(got, Reference(104, 10))) << procs_->Logs();
  int retries = 0;
  for (const auto& s : got.steps) retries += s.retries;
  EXPECT_GT(retries, 0) << "stages were down: some steps must have needed a retry";
}

TEST_F(Pipeline, EightRobotsAtOnceNoCrossTalk) {
  procs_->Start(testing::PipelineProcesses::AllOn("cyclone"));
  auto client = Client("cyclone");
  constexpr int kRobots = 8, kShort = 6;
  std::vector<EpisodeResult> got(kRobots);
  std::vector<std::thread> robots;
  for (int i = 0; i < kRobots; ++i) {
    robots.emplace_back([&, i] { got[i] = client->RunEpisode(200 + i, 50 + i, 50 + i, kShort); });
  }
  for (auto& t : robots) t.join();
  for (int i = 0; i < kRobots; ++i) {
    EXPECT_TRUE(SameChunks(got[i], Reference(200 + i, 50 + i, kShort))) << "robot " << i << "\n" << procs_->Logs();
  }
}

TEST_F(Pipeline, StatelessStagesRunAsSeveralInstances) {
  // Two encoders and two action experts answer every request; the results are
  // identical, so the duplicates are harmless and the actions unchanged.
  procs_->Start({{"encoder", "cyclone", {}}, {"encoder:2", "fastdds", {}}, {"memory", "cyclone", {}},
                 {"reasoner", "cyclone", {}}, {"action_expert", "cyclone", {}}, {"action_expert:2", "fastdds", {}}});
  auto client = Client("cyclone");
  EXPECT_TRUE(SameChunks(client->RunEpisode(105, 11, 11, 8), Reference(105, 11, 8))) << procs_->Logs();
}

TEST_F(Pipeline, TwoMemoryShardsServeEachEpisodeOnce) {
  procs_->Start({{"encoder", "cyclone", {}}, {"memory:0", "cyclone", {"--shard", "0/2"}},
                 {"memory:1", "cyclone", {"--shard", "1/2"}}, {"reasoner", "cyclone", {}},
                 {"action_expert", "cyclone", {}}});
  auto client = Client("cyclone");
  std::set<int> shards_used;
  for (int64_t ep = 301; ep <= 304; ++ep) {
    shards_used.insert(memory::ShardOf(ep, 2));
    EXPECT_TRUE(SameChunks(client->RunEpisode(ep, ep, ep, 4), Reference(ep, ep, 4))) << procs_->Logs();
  }
  ASSERT_EQ(shards_used.size(), 2u) << "pick episode ids that cover both shards";
  // Each store holds exactly the episodes of its shard.
  for (int shard = 0; shard < 2; ++shard) {
    std::unique_ptr<memory::VaultStore> store;
    const std::string path = dir_ + "/memory-data/vaults-shard" + std::to_string(shard) + "of2.db";
    ASSERT_TRUE(memory::VaultStore::Open(path, false, &store).ok()) << path;
    std::vector<int64_t> ids;
    ASSERT_TRUE(store->ListEpisodes(&ids).ok());
    for (int64_t ep = 301; ep <= 304; ++ep) {
      bool has = std::find(ids.begin(), ids.end(), ep) != ids.end();
      EXPECT_EQ(has, memory::ShardOf(ep, 2) == shard) << "episode " << ep << " shard " << shard;
    }
  }
}

}  // namespace
}  // namespace lamem

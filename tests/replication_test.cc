// The replicated memory service over real processes and a real DDS domain
// (loopback, a domain of this test's own): two replicas of the one shard
// (--replica 0/2 on Cyclone DDS, 1/2 on Fast DDS: the state transfer
// crosses vendors) and several robots at once, every ActionChunk
// compared byte for byte with the in-process policy, 0 lost steps:
//  * kill -9 of one replica at a random step (restarted on its own store, it
//    catches up from the live one), then of the other replica together with
//    the reasoner at a later random step;
//  * a replica restarted on an empty data dir catches up from its peer by
//    state transfer, then the other replica is killed for good: the caught-up
//    one carries every episode on alone.
// The kill steps come from a seeded generator; the seed is printed
// (LAMEM_TEST_SEED repeats a run).
#include <gtest/gtest.h>

#include <cstdlib>
#include <filesystem>
#include <random>
#include <thread>

#include "services/memory/vault_store.h"
#include "services/robot/inprocess_policy.h"
#include "services/robot/robot_client.h"
#include "tests/support/pipeline_fixture.h"
#include "tests/support/test_domain.h"

namespace lamem {
namespace {

using namespace std::chrono_literals;
using robot::EpisodeResult;

constexpr int kRobots = 3;
constexpr int kSteps = 24;

robot::RobotClientConfig ClientConfig() {
  robot::RobotClientConfig c;
  c.step_deadline = 4000ms;
  c.max_retries = 8;
  return c;
}

uint64_t Seed() {
  const char* s = std::getenv("LAMEM_TEST_SEED");
  const uint64_t seed = s && *s ? std::strtoull(s, nullptr, 10) : std::random_device{}();
  std::printf("replication_test: seed %llu (LAMEM_TEST_SEED=%llu repeats this run)\n",
              static_cast<unsigned long long>(seed), static_cast<unsigned long long>(seed));
  return seed;
}

class Replication : public ::testing::Test {
 protected:
  void SetUp() override {
    domain_ = testing::ClaimTestDomain();
    dir_ = MakeTempDir("lamem-replication");
    procs_ = std::make_unique<testing::PipelineProcesses>(domain_, testing::TinyCheckpoint(), dir_);
    std::unique_ptr<robot::InProcessPolicy> p;
    Status s = robot::InProcessPolicy::Create(testing::TinyCheckpoint(), &p);
    ASSERT_TRUE(s.ok()) << s.ToString();
    for (int r = 0; r < kRobots; ++r) {
      reference_.push_back(robot::RunEpisode(*p, ClientConfig(), Episode(r), Episode(r), Episode(r), kSteps));
    }
  }
  void TearDown() override {
    procs_.reset();
    // Kept, with the logs and stores, on failure (or with LAMEM_TEST_KEEP=1).
    if (!HasFailure() && !std::getenv("LAMEM_TEST_KEEP")) std::filesystem::remove_all(dir_);
  }
  static int64_t Episode(int robot) { return 700 + robot; }
  // Whether the store at `path` (a live replica's, read-only) holds episode
  // `id` written up to `step` within `timeout`.
  static bool StoreReaches(const std::string& path, int64_t id, int32_t step, std::chrono::milliseconds timeout) {
    const auto until = std::chrono::steady_clock::now() + timeout;
    int32_t last = -1;
    do {
      std::unique_ptr<memory::VaultStore> store;
      memory::StoredEpisode e;
      if (memory::VaultStore::OpenReadOnly(path, &store).ok() && store->LoadEpisode(id, &e).ok()) {
        last = e.last_written_step;
        if (last >= step) return true;
      }
      std::this_thread::sleep_for(50ms);
    } while (std::chrono::steady_clock::now() < until);
    std::printf("replication_test: episode %lld written up to step %d, not %d, in %s\n", static_cast<long long>(id),
                last, step, path.c_str());
    return false;
  }
  testing::ServiceSpec Replica(int j, std::vector<std::string> extra = {}) const {
    std::vector<std::string> a = {"--replica", std::to_string(j) + "/2"};
    a.insert(a.end(), extra.begin(), extra.end());
    return {j == 0 ? "memory" : "memory:1", j == 0 ? "cyclone" : "fastdds", a};
  }
  // Starts the pipeline with both replicas; returns the robots' client.
  std::unique_ptr<robot::RobotClient> Start() {
    procs_->Start({{"encoder", "cyclone", {}}, Replica(0), Replica(1), {"reasoner", "cyclone", {}},
                   {"action_expert", "cyclone", {}}});
    transport::Options o;
    o.domain_id = domain_;
    participant_ = transport::Participant::Create(o);
    auto c = std::make_unique<robot::RobotClient>(*participant_, ClientConfig());
    EXPECT_TRUE(c->WaitForPipeline(90s)) << procs_->Logs();
    for (const char* m : {"memory", "memory:1"})
      EXPECT_TRUE(procs_->Get(m)->WaitForLine("event=caught_up", 30s)) << procs_->Logs();
    return c;
  }
  // Robot 0 calls `chaos` before each of its steps; the others just run.
  void RunRobots(robot::RobotClient& client, const std::function<void(int32_t)>& chaos) {
    std::vector<EpisodeResult> got(kRobots);
    std::vector<std::thread> robots;
    for (int r = 0; r < kRobots; ++r) {
      robots.emplace_back([&, r] {
        got[r] = client.RunEpisode(Episode(r), Episode(r), Episode(r), kSteps,
                                   r == 0 ? chaos : std::function<void(int32_t)>());
      });
    }
    for (auto& t : robots) t.join();
    int lost = 0, mismatched = 0, errors = 0, retries = 0;
    for (int r = 0; r < kRobots; ++r) {
      lost += kSteps - static_cast<int>(got[r].steps.size());
      errors += static_cast<int>(got[r].errors.size());
      for (const auto& st : got[r].steps) retries += st.retries;
      for (const auto& e : got[r].errors)
        std::printf("replication_test: robot %d step %d: %s %s %s\n", r, e.step, e.stage.c_str(),
                    ErrorCodeName(static_cast<ErrorCode>(e.code)), e.message.c_str());
      for (size_t i = 0; i < got[r].steps.size() && i < reference_[r].steps.size(); ++i)
        mismatched += !(got[r].steps[i].chunk.actions == reference_[r].steps[i].chunk.actions);
      EXPECT_TRUE(got[r].completed) << "robot " << r;
    }
    std::printf("replication_test: %d robots x %d steps: %d lost, %d mismatched, %d retries, %d service errors\n",
                kRobots, kSteps, lost, mismatched, retries, errors);
    EXPECT_EQ(lost, 0) << procs_->Logs();
    EXPECT_EQ(mismatched, 0) << procs_->Logs();
  }

  uint32_t domain_ = 0;
  std::string dir_;
  std::vector<EpisodeResult> reference_;
  std::unique_ptr<transport::Participant> participant_;
  std::unique_ptr<testing::PipelineProcesses> procs_;
};

TEST_F(Replication, KillingAReplicaThenTheOtherWithTheReasonerLosesNothing) {
  std::mt19937_64 g(Seed());
  const int first = std::uniform_int_distribution<int>(3, 8)(g);
  const int second = std::uniform_int_distribution<int>(first + 6, kSteps - 4)(g);
  std::printf("replication_test: kill -9 replica 0 before step %d, replica 1 + reasoner before step %d\n", first,
              second);
  auto client = Start();
  std::thread restarts;
  RunRobots(*client, [&](int32_t step) {
    if (step == first) {
      procs_->Kill9("memory");
      std::this_thread::sleep_for(300ms);
      procs_->Start(Replica(0));  // on its own store, now behind: catches up from replica 1
    }
    if (step == second) {
      // Restarted behind replica 1, it must have caught up from it (not timed out alone).
      ASSERT_TRUE(procs_->Get("memory")->WaitForLine("event=caught_up why=\"a peer replica answered\"", 30s))
          << procs_->Logs();
      procs_->Kill9("memory:1");
      procs_->Kill9("reasoner");
      restarts = std::thread([this] {
        std::this_thread::sleep_for(1s);
        procs_->Start(testing::ServiceSpec{"reasoner", "cyclone", {}});
        procs_->Start(Replica(1));
      });
    }
  });
  if (restarts.joinable()) restarts.join();
}

TEST_F(Replication, AReplicaRestartedOnAnEmptyDataDirCatchesUpAndCarriesOnAlone) {
  std::mt19937_64 g(Seed());
  const int first = std::uniform_int_distribution<int>(3, 8)(g);
  const int second = std::uniform_int_distribution<int>(first + 4, kSteps - 4)(g);
  std::printf("replication_test: replica 1 restarted empty before step %d, replica 0 killed before step %d\n",
              first, second);
  const std::string own = dir_ + "/replica1-data";
  auto client = Start();
  RunRobots(*client, [&](int32_t step) {
    if (step == first) {
      procs_->Kill9("memory:1");
      std::filesystem::remove_all(own);  // its disk is gone: a fresh, empty data dir
      procs_->Start(Replica(1, {"--data-dir", own}));
      ASSERT_TRUE(procs_->Get("memory:1")->WaitForLine("event=caught_up why=\"a peer replica answered\"", 30s))
          << procs_->Logs();
    }
    if (step == second) {
      ASSERT_TRUE(procs_->Get("memory:1")->WaitForLine("episode_installed_from_peer", 1s)) << procs_->Logs();
      // As docs/OPERATIONS.md ("Replicas") asks: the other replica goes only
      // once this one is current. A replica stalled for more steps than the
      // stream history holds repairs the lost inputs from its peer, which
      // needs the peer alive until then.
      ASSERT_TRUE(StoreReaches(own + "/vaults-shard0of1-replica1.db", Episode(0), step - 1, 10s)) << procs_->Logs();
      procs_->Kill9("memory");  // for good: replica 1 alone serves from here
    }
  });
  EXPECT_TRUE(std::filesystem::exists(own + "/vaults-shard0of1-replica1.db"));
}

}  // namespace
}  // namespace lamem

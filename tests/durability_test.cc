// The memory service's store under damage, over real processes and a real
// DDS domain (loopback, a domain of this test's own):
//  * bytes flipped inside one stored vault unit: that episode is answered
//    CORRUPT_DATA, an episode open across the restart gives exactly the
//    in-process actions, a copy of the damaged store is kept, and
//    `lamem-inspect vault` lists the intact episode and the damaged one
//    (exit code 3);
//  * the `-wal` deleted or truncated after commits (kill -9 first, so the
//    commits live only there): the loss is reported as DATA_LOST, not as a
//    timeout or OUT_OF_ORDER;
//  * a burst of episode starts beyond --max-open-episodes, or beyond the
//    request queue: every start is served or answered, none disappears;
//  * a stage without a store (the encoder) refuses an episode beyond its cap
//    and frees an idle one's caches after --episode-idle-timeout-s.
#include <gtest/gtest.h>
#include <sqlite3.h>

#include <filesystem>
#include <fstream>
#include <set>
#include <thread>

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

robot::RobotClientConfig ClientConfig() {
  robot::RobotClientConfig c;
  c.step_deadline = 4000ms;
  c.max_retries = 8;
  return c;
}

EpisodeResult Reference(int64_t episode, int64_t seed, int steps) {
  std::unique_ptr<robot::InProcessPolicy> p;
  Status s = robot::InProcessPolicy::Create(testing::TinyCheckpoint(), &p);
  EXPECT_TRUE(s.ok()) << s.ToString();
  return robot::RunEpisode(*p, ClientConfig(), episode, static_cast<uint64_t>(seed), seed, steps);
}

::testing::AssertionResult SameChunks(const EpisodeResult& a, const EpisodeResult& b) {
  if (!a.completed || !b.completed) return ::testing::AssertionFailure() << "incomplete episode";
  if (a.steps.size() != b.steps.size()) return ::testing::AssertionFailure() << "step counts differ";
  for (size_t i = 0; i < a.steps.size(); ++i)
    if (!(a.steps[i].chunk.actions == b.steps[i].chunk.actions))
      return ::testing::AssertionFailure() << "chunk of step " << i << " differs";
  return ::testing::AssertionSuccess();
}

bool HasError(const EpisodeResult& r, const std::string& stage, ErrorCode code, std::string* seen) {
  bool found = false;
  for (const auto& e : r.errors) {
    *seen += "  step " + std::to_string(e.step) + " " + e.stage + " " + ErrorCodeName(static_cast<ErrorCode>(e.code)) +
             " " + e.message + "\n";
    found |= e.stage == stage && e.code == static_cast<int32_t>(code);
  }
  return found;
}

std::string ReadFile(const std::string& path) {
  std::ifstream f(path, std::ios::binary);
  return std::string((std::istreambuf_iterator<char>(f)), std::istreambuf_iterator<char>());
}

// Runs lamem-inspect vault on `store`; returns its exit status, output in *out.
int InspectVault(const std::string& store, const std::string& log, std::string* out) {
  ChildProcess p({BinDir() + "/lamem-inspect", "vault", store}, log);
  const int rc = p.Wait(60s);
  *out = p.ReadLog();
  return rc;
}

// Flips 64 bytes in the middle of one stored vault unit of `episode`, in the
// database file itself (the service was stopped cleanly: no -wal), the way a
// bad disk sector would: the page still reads, the record still decodes.
void FlipInsideAUnit(const std::string& store, int64_t episode) {
  ASSERT_FALSE(std::filesystem::exists(store + "-wal")) << "expected a checkpointed store";
  std::string record;
  {
    sqlite3* db;
    ASSERT_EQ(sqlite3_open_v2(store.c_str(), &db, SQLITE_OPEN_READONLY, nullptr), SQLITE_OK);
    sqlite3_stmt* q;
    const std::string sql = "SELECT record FROM units WHERE episode_id=" + std::to_string(episode) + " LIMIT 1";
    ASSERT_EQ(sqlite3_prepare_v2(db, sql.c_str(), -1, &q, nullptr), SQLITE_OK);
    ASSERT_EQ(sqlite3_step(q), SQLITE_ROW);
    record.assign(static_cast<const char*>(sqlite3_column_blob(q, 0)), sqlite3_column_bytes(q, 0));
    sqlite3_finalize(q);
    sqlite3_close(db);
  }
  ASSERT_GT(record.size(), 512u);
  std::string file = ReadFile(store);
  // A window from the middle of the record (its values) that lies on one page.
  size_t at = std::string::npos;
  for (size_t off = record.size() / 2; off + 64 < record.size() && at == std::string::npos; off += 97) {
    at = file.find(record.substr(off, 64));
  }
  ASSERT_NE(at, std::string::npos) << "the unit's bytes were not found in " << store;
  for (size_t i = 0; i < 64; ++i) file[at + i] = static_cast<char>(file[at + i] ^ 0x5a);
  std::ofstream(store, std::ios::binary | std::ios::trunc) << file;
}

class Durability : public ::testing::Test {
 protected:
  void SetUp() override {
    domain_ = testing::ClaimTestDomain();
    dir_ = MakeTempDir("lamem-durability");
    store_ = dir_ + "/memory-data/vaults-shard0of1.db";
    procs_ = std::make_unique<testing::PipelineProcesses>(domain_, testing::TinyCheckpoint(), dir_);
  }
  void TearDown() override {
    procs_.reset();  // the services first
    if (!HasFailure()) std::filesystem::remove_all(dir_);  // kept, with the logs and stores, on failure
  }
  std::unique_ptr<robot::RobotClient> Client() {
    transport::Options o;
    o.domain_id = domain_;
    participant_ = transport::Participant::Create(o);
    auto c = std::make_unique<robot::RobotClient>(*participant_, ClientConfig());
    EXPECT_TRUE(c->WaitForPipeline(90s)) << procs_->Logs();
    return c;
  }
  std::string DamagedCopies() const {
    std::string found;
    for (const auto& e : std::filesystem::directory_iterator(dir_ + "/memory-data"))
      if (e.path().filename().string().find("vaults-shard0of1.db.damaged-") == 0) found += e.path().string() + " ";
    return found;
  }
  // A robot runs `episode`; before step `at` the memory is killed, its -wal
  // damaged by `damage`, and it is started again. The loss must be named.
  void ExpectWalLossReported(int64_t episode, const std::function<void(const std::string&)>& damage) {
    procs_->Start(testing::PipelineProcesses::AllOn("cyclone"));
    auto client = Client();
    EpisodeResult r = client->RunEpisode(episode, episode, episode, 10, [&](int32_t step) {
      if (step != 6) return;
      procs_->Kill9("memory");
      ASSERT_TRUE(std::filesystem::exists(store_ + "-wal"));
      damage(store_ + "-wal");
      procs_->Start(testing::ServiceSpec{"memory", "cyclone", {}});
    });
    EXPECT_FALSE(r.completed);
    std::string seen;
    EXPECT_TRUE(HasError(r, "memory", ErrorCode::kDataLost, &seen)) << "errors:\n" << seen << procs_->Logs();
    const std::string log = procs_->Get("memory")->ReadLog();
    EXPECT_NE(log.find("event=episode_quarantined code=DATA_LOST"), std::string::npos) << log;
    EXPECT_NE(log.find("event=store_damaged"), std::string::npos) << log;
    EXPECT_FALSE(DamagedCopies().empty()) << "no copy of the store was kept";
    std::string out;
    EXPECT_EQ(InspectVault(store_, dir_ + "/inspect.log", &out), 3) << out;
    EXPECT_NE(out.find("episode " + std::to_string(episode) + "  DAMAGED  DATA_LOST"), std::string::npos) << out;
  }

  uint32_t domain_ = 0;
  std::string dir_, store_;
  std::unique_ptr<transport::Participant> participant_;
  std::unique_ptr<testing::PipelineProcesses> procs_;
};

TEST_F(Durability, FlippedBytesInOneUnitQuarantineOnlyThatEpisode) {
  procs_->Start(testing::PipelineProcesses::AllOn("cyclone"));
  auto client = Client();
  EpisodeResult a = client->RunEpisode(401, 41, 41, 6);
  ASSERT_TRUE(SameChunks(a, Reference(401, 41, 6))) << procs_->Logs();
  // Episode 402 is open across the damage and the restart.
  EpisodeResult b = client->RunEpisode(402, 42, 42, 10, [&](int32_t step) {
    if (step != 5) return;
    procs_->Stop("memory");
    FlipInsideAUnit(store_, 401);
    procs_->Start(testing::ServiceSpec{"memory", "cyclone", {}});
  });
  EXPECT_TRUE(SameChunks(b, Reference(402, 42, 10))) << procs_->Logs();
  const std::string log = procs_->Get("memory")->ReadLog();
  EXPECT_NE(log.find("ep=401 step=-1 event=episode_quarantined code=CORRUPT_DATA"), std::string::npos) << log;
  EXPECT_NE(log.find("unit record fails its checksum"), std::string::npos) << log;
  EXPECT_NE(log.find("event=store_damaged"), std::string::npos) << log;
  const std::string copies = DamagedCopies();
  ASSERT_FALSE(copies.empty()) << "no copy of the damaged store was kept";
  // The damaged episode is answered with CORRUPT_DATA, not served.
  EpisodeResult again = client->RunEpisode(401, 41, 41, 2);
  EXPECT_FALSE(again.completed);
  std::string seen;
  EXPECT_TRUE(HasError(again, "memory", ErrorCode::kCorruptData, &seen)) << seen;
  // The inspector lists both: the intact one as usual, the damaged one with why; exit code 3.
  std::string out;
  EXPECT_EQ(InspectVault(store_, dir_ + "/inspect.log", &out), 3) << out;
  EXPECT_NE(out.find("episode 401  DAMAGED  CORRUPT_DATA"), std::string::npos) << out;
  EXPECT_NE(out.find("episode 402  closed  last step 9"), std::string::npos) << out;
}

TEST_F(Durability, DeletedWalIsReportedAsDataLost) {
  ExpectWalLossReported(403, [](const std::string& wal) { std::filesystem::remove(wal); });
}

TEST_F(Durability, TruncatedWalIsReportedAsDataLost) {
  ExpectWalLossReported(404, [](const std::string& wal) {
    std::filesystem::resize_file(wal, std::filesystem::file_size(wal) / 2);
  });
}

// An outside DDS client on `domain` (not one of the pipeline's processes)
// that collects every ServiceError.
struct OutsideClient {
  explicit OutsideClient(uint32_t domain) {
    transport::Options o;
    o.domain_id = domain;
    p = transport::Participant::Create(o);
    er = p->CreateReader<msg::ServiceError>(topics::kServiceError.name, topics::kServiceError.qos, errors.Callback());
  }
  std::unique_ptr<transport::Participant> p;
  testing::Collector<msg::ServiceError> errors;
  std::unique_ptr<transport::Reader<msg::ServiceError>> er;
};

// Starts `n` episodes at once from an outside client against a memory service
// started with `args`; returns, per episode id, what answered it: "served"
// (a VaultState) or the ServiceError's code name.
std::map<int64_t, std::string> BurstOfStarts(testing::PipelineProcesses& procs, uint32_t domain,
                                             const std::vector<std::string>& args, int64_t first, int n) {
  procs.Start(testing::ServiceSpec{"memory", "cyclone", args});
  EXPECT_TRUE(procs.Get("memory")->WaitForLine("event=ready", 60s)) << procs.Logs();
  OutsideClient client(domain);
  auto& p = client.p;
  auto& errors = client.errors;
  testing::Collector<msg::VaultState> states;
  auto sr = p->CreateReader<msg::VaultState>(topics::kVaultState.name, topics::kVaultState.qos, states.Callback());
  auto ctl = p->CreateWriter<msg::EpisodeControl>(topics::kEpisodeControl.name, topics::kEpisodeControl.qos);
  EXPECT_TRUE(transport::PollUntil([&] { return ctl->MatchedReaders() > 0; }, 20s));
  std::this_thread::sleep_for(300ms);
  for (int i = 0; i < n; ++i) {
    msg::EpisodeControl c;
    c.episode_id = first + i;
    c.command = static_cast<uint8_t>(msg::EpisodeCommand::kStart);
    c.instruction = "stack the blocks";
    ctl->Write(c);
  }
  std::map<int64_t, std::string> answer;
  transport::PollUntil(
      [&] {
        answer.clear();
        for (const auto& s : states.Items()) answer[s.episode_id] = "served";
        for (const auto& e : errors.Items())
          if (e.stage == "memory") answer.emplace(e.episode_id, ErrorCodeName(static_cast<ErrorCode>(e.code)));
        return answer.size() >= static_cast<size_t>(n);
      },
      30s);
  return answer;
}

TEST_F(Durability, StartsBeyondTheCapAreEachAnswered) {
  constexpr int kStarts = 40, kCap = 5;
  auto answer = BurstOfStarts(*procs_, domain_, {"--max-open-episodes", std::to_string(kCap)}, 601, kStarts);
  int served = 0, refused = 0;
  for (const auto& [id, what] : answer) {
    served += what == "served";
    refused += what == "RESOURCE_EXHAUSTED";
  }
  EXPECT_EQ(answer.size(), static_cast<size_t>(kStarts)) << "some start was neither served nor answered";
  EXPECT_EQ(served, kCap);
  EXPECT_EQ(refused, kStarts - kCap);
}

TEST_F(Durability, AQueueOverflowIsAnsweredNotDropped) {
  constexpr int kStarts = 300;
  auto answer = BurstOfStarts(*procs_, domain_, {"--queue-capacity", "2"}, 701, kStarts);
  int served = 0, unavailable = 0;
  for (const auto& [id, what] : answer) {
    served += what == "served";
    unavailable += what == "UNAVAILABLE";
  }
  EXPECT_EQ(answer.size(), static_cast<size_t>(kStarts)) << "some start was neither served nor answered";
  EXPECT_EQ(served + unavailable, kStarts);
  // How many overflowed depends on timing; each one logged is one answered.
  const std::string log = procs_->Get("memory")->ReadLog();
  size_t overflows = 0;
  for (size_t at = 0; (at = log.find("answered=yes", at)) != std::string::npos; ++at) ++overflows;
  EXPECT_EQ(overflows, static_cast<size_t>(unavailable)) << log;
  std::printf("%d starts: %d served, %d answered UNAVAILABLE (queue of 2)\n", kStarts, served, unavailable);
}

TEST_F(Durability, TheEncoderCapsEpisodesAndFreesIdleOnes) {
  procs_->Start(testing::ServiceSpec{"encoder", "cyclone", {"--max-open-episodes", "1", "--episode-idle-timeout-s", "2"}});
  OutsideClient client(domain_);
  auto& p = client.p;
  auto& errors = client.errors;
  testing::Collector<msg::EncodedObservation> encoded;
  auto en = p->CreateReader<msg::EncodedObservation>(topics::kEncodedObservation.name,
                                                     topics::kEncodedObservation.qos, encoded.Callback());
  auto obs = p->CreateWriter<msg::Observation>(topics::kObservation.name, topics::kObservation.qos);
  ASSERT_TRUE(transport::PollUntil([&] { return obs->MatchedReaders() > 0 && en->MatchedWriters() > 0; }, 60s))
      << procs_->Logs();
  auto observation = [](int64_t episode) {
    msg::Observation m;
    m.episode_id = episode;
    m.step = 0;
    m.instruction = "pick it up";
    m.width = m.height = 112;
    m.image.assign(112 * 112 * 3, 128);
    return m;
  };
  // Sends until the encoder answers (the first samples after matching may be lost).
  auto answered = [&](int64_t episode, const std::function<bool()>& got) {
    for (int i = 0; i < 20 && !got(); ++i) {
      obs->Write(observation(episode));
      std::this_thread::sleep_for(300ms);
    }
    return got();
  };
  auto encoded_of = [&](int64_t ep) {
    return [&, ep] { return encoded.WaitFor([ep](const msg::EncodedObservation& e) { return e.episode_id == ep; }, 0ms); };
  };
  auto refused = [&](int64_t ep) {
    return [&, ep] {
      return errors.WaitFor(
          [ep](const msg::ServiceError& e) {
            return e.episode_id == ep && e.stage == "encoder" &&
                   e.code == static_cast<int32_t>(ErrorCode::kResourceExhausted);
          },
          0ms);
    };
  };
  ASSERT_TRUE(answered(801, encoded_of(801))) << procs_->Logs();
  EXPECT_TRUE(answered(802, refused(802))) << "a second episode beyond a cap of 1 must be refused\n" << procs_->Logs();
  EXPECT_FALSE(encoded_of(802)());
  // Idle for two seconds: 801's caches are freed, and 802 is served.
  EXPECT_TRUE(procs_->Get("encoder")->WaitForLine("ep=801 step=-1 event=episode_idle_freed", 10s)) << procs_->Logs();
  EXPECT_TRUE(answered(802, encoded_of(802))) << procs_->Logs();
}

}  // namespace
}  // namespace lamem

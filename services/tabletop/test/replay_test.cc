// A policy that sends every observation through the real pipeline but
// executes the expert's plan (ExpertPolicy with `through`) reproduces the
// expert's own outcome exactly: same success, same number of actions, same
// final state. In-process (every stage class) and distributed (the four
// services as processes over DDS).
#include <gtest/gtest.h>

#include "services/robot/inprocess_policy.h"
#include "services/tabletop/expert_policy.h"
#include "tests/support/pipeline_fixture.h"
#include "tests/support/test_domain.h"

namespace lamem::tabletop {
namespace {

using namespace std::chrono_literals;

struct Outcome3 {
  bool success;
  int env_steps;
  float gx, gy, gz;
  size_t queries;
};

Outcome3 RunReplay(robot::Policy* through, const std::string& task, uint64_t seed, int64_t episode,
             const robot::RobotClientConfig& cfg, std::vector<msg::ServiceError>* errors) {
  std::unique_ptr<TabletopEnv> env;
  EXPECT_TRUE(TabletopEnv::Create(task, seed, {}, &env).ok());
  ExpertPolicy p(16, through);
  p.Reset(env.get(), seed);
  robot::EpisodeResult r = robot::RunEpisode(p, cfg, episode, *env, static_cast<int64_t>(seed), env->task().budget());
  EXPECT_TRUE(r.completed) << task;
  if (errors) *errors = r.errors;
  for (const auto& e : r.errors) ADD_FAILURE() << task << " step " << e.step << " [" << e.stage << "] " << e.message;
  const Gripper& g = env->world().gripper;
  return {r.success, r.env_steps, g.x, g.y, g.z, r.steps.size()};
}

void ExpectSame(const Outcome3& a, const Outcome3& b, const std::string& what) {
  EXPECT_EQ(a.success, b.success) << what;
  EXPECT_EQ(a.env_steps, b.env_steps) << what;
  EXPECT_EQ(a.queries, b.queries) << what;
  EXPECT_FLOAT_EQ(a.gx, b.gx) << what;
  EXPECT_FLOAT_EQ(a.gy, b.gy) << what;
  EXPECT_FLOAT_EQ(a.gz, b.gz) << what;
}

robot::RobotClientConfig OpenLoop8() {
  robot::RobotClientConfig c;
  c.ensemble = false;
  c.execute_steps = 8;  // fewer queries: the test stays short on 2 cores
  c.step_deadline = 8000ms;
  c.max_retries = 8;
  return c;
}

TEST(ExpertReplay, InProcessPipelineReproducesTheExpert) {
  std::unique_ptr<robot::InProcessPolicy> pipe;
  Status s = robot::InProcessPolicy::Create(testing::TinyCheckpoint(), &pipe);
  ASSERT_TRUE(s.ok()) << s.ToString();
  int64_t ep = 1;
  for (const auto& task : TaskNames()) {
    const uint64_t seed = 1000000000 + 7;
    std::vector<msg::ServiceError> errors;
    Outcome3 direct = RunReplay(nullptr, task, seed, ep++, OpenLoop8(), nullptr);
    Outcome3 replay = RunReplay(pipe.get(), task, seed, ep++, OpenLoop8(), &errors);
    EXPECT_TRUE(direct.success) << task;
    ExpectSame(direct, replay, task);
    EXPECT_TRUE(errors.empty()) << task << ": " << (errors.empty() ? "" : errors[0].message);
  }
}

TEST(ExpertReplay, DistributedPipelineReproducesTheExpert) {
  const uint32_t domain = lamem::testing::ClaimTestDomain();
  const std::string dir = MakeTempDir("lamem-tabletop-replay");
  lamem::testing::RunningPipeline run(domain, lamem::testing::TinyCheckpoint(), dir,
                                      lamem::testing::PipelineProcesses::AllOn("cyclone"), "cyclone", OpenLoop8(),
                                      120s);
  ASSERT_TRUE(run.ready()) << run.procs().Logs();
  robot::RobotClient& client = run.client();
  lamem::testing::PipelineProcesses& procs = run.procs();
  int64_t ep = 100;
  for (const std::string task : {"hidden", "count"}) {  // one visual, one progress memory task
    const uint64_t seed = 1000000000 + 3;
    std::vector<msg::ServiceError> errors;
    Outcome3 direct = RunReplay(nullptr, task, seed, ep++, OpenLoop8(), nullptr);
    Outcome3 replay = RunReplay(&client, task, seed, ep++, OpenLoop8(), &errors);
    EXPECT_TRUE(direct.success) << task;
    ExpectSame(direct, replay, task);
    EXPECT_TRUE(errors.empty()) << task << ": " << (errors.empty() ? "" : errors[0].message) << procs.Logs();
  }
}

}  // namespace
}  // namespace lamem::tabletop

// Every scripted expert solves its task on >= 98% of 200 seeds (kinematics
// and task logic only, no rendering: this is the fast test).
#include <gtest/gtest.h>

#include "services/tabletop/env.h"
#include "services/tabletop/expert.h"

namespace lamem::tabletop {
namespace {

class ExpertSolves : public ::testing::TestWithParam<std::string> {};

TEST_P(ExpertSolves, AtLeast98PercentOf200Seeds) {
  int ok = 0, created = 0;
  std::string failures;
  for (uint64_t seed = 0; seed < 200; ++seed) {
    std::unique_ptr<TabletopEnv> env;
    Status s = TabletopEnv::Create(GetParam(), seed, {}, &env);
    ASSERT_TRUE(s.ok()) << s.ToString();
    ++created;
    Expert expert({.seed = seed});
    while (!env->Done()) ASSERT_TRUE(env->Apply(expert.Act(*env).data()).ok());
    if (env->Success()) {
      ++ok;
    } else if (failures.size() < 200) {
      failures += " " + std::to_string(seed) + (env->outcome() == Outcome::kFailure ? "F" : "T");
    }
  }
  RecordProperty("successes", ok);
  std::printf("%s: expert solves %d/%d\n", GetParam().c_str(), ok, created);
  EXPECT_GE(ok, 196) << "failed seeds (F failure, T out of steps):" << failures;
}

INSTANTIATE_TEST_SUITE_P(AllTasks, ExpertSolves, ::testing::ValuesIn(TaskNames()));

}  // namespace
}  // namespace lamem::tabletop

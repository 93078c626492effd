// ChildProcess: a child outlives the thread that started it, and dies with the
// process that started it (PR_SET_PDEATHSIG, which the kernel ties to the
// forking thread; see the Spawner in subprocess.cc).
#include "common/subprocess.h"

#include <gtest/gtest.h>
#include <signal.h>

#include <chrono>
#include <memory>
#include <thread>

namespace lamem {
namespace {

using namespace std::chrono_literals;

TEST(ChildProcess, OutlivesTheThreadThatStartedIt) {
  const std::string dir = MakeTempDir("lamem-subprocess");
  std::unique_ptr<ChildProcess> child;
  // A restart from a short-lived thread, as the pipeline tests and a delayed
  // restart do. The thread returns only once the child runs its own program,
  // i.e. after the child armed PR_SET_PDEATHSIG (before exec).
  std::thread([&] {
    child = std::make_unique<ChildProcess>(std::vector<std::string>{"/bin/sh", "-c", "echo ready; exec sleep 30"},
                                           dir + "/sleep.log");
    child->WaitForLine("ready", 5s);
  }).join();
  ASSERT_NE(child, nullptr);
  ASSERT_NE(child->ReadLog().find("ready"), std::string::npos);
  std::this_thread::sleep_for(300ms);
  EXPECT_TRUE(child->Running()) << "the child got the starting thread's death signal";
  child->Signal(SIGTERM);
  EXPECT_EQ(child->Wait(5s), 128 + SIGTERM);
}

TEST(ChildProcess, ReportsTheExitStatusAndTheLog) {
  const std::string dir = MakeTempDir("lamem-subprocess");
  ChildProcess child({"/bin/sh", "-c", "echo ready; exit 3"}, dir + "/sh.log");
  EXPECT_TRUE(child.WaitForLine("ready", 5s)) << child.ReadLog();
  EXPECT_EQ(child.Wait(5s), 3);
  EXPECT_FALSE(child.Running());
}

TEST(ChildProcess, AMissingExecutableExitsWith127) {
  const std::string dir = MakeTempDir("lamem-subprocess");
  ChildProcess child({"/nonexistent/lamem-nothing"}, dir + "/none.log");
  EXPECT_EQ(child.Wait(5s), 127);
}

}  // namespace
}  // namespace lamem

// lamem-launch over the real services on the tiny checkpoint: a clean run
// exits with the sim's status and stops every service with SIGTERM; a
// service killed with SIGKILL is restarted and counted; --memory-replicas 2
// runs two memory processes of the shard; a service that can
// never start (corrupt vault store) is given up on with its log's reason.
// A launcher killed with SIGKILL leaves no service running. lamem-eval
// refuses a reused run dir and a handoff to the expert, and on SIGTERM
// writes the episodes that finished.
#include <gtest/gtest.h>
#include <signal.h>
#include <sys/stat.h>

#include <filesystem>
#include <fstream>
#include <regex>
#include <thread>

#include <nlohmann/json.hpp>

#include "common/subprocess.h"
#include "tests/support/test_domain.h"

namespace lamem {
namespace {

std::string Checkpoint() {
  const char* src = std::getenv("LAMEM_SOURCE_DIR");
  return std::string(src && *src ? src : ".") + "/checkpoints/tiny-untrained";
}

// The README main command's checkpoint (scripts/run.sh): the trained default.
std::string DefaultCheckpoint() {
  const char* src = std::getenv("LAMEM_SOURCE_DIR");
  return std::string(src && *src ? src : ".") + "/checkpoints/tiny-tabletop";
}

std::vector<std::string> LaunchArgs(const std::string& run_dir, int steps) {
  return {"lamem-launch", "--checkpoint", Checkpoint(), "--episodes", "1", "--steps", std::to_string(steps),
          "--domain", std::to_string(testing::ClaimTestDomain()), "--run-dir", run_dir};
}

nlohmann::json ReadJson(const std::string& path) {
  std::ifstream f(path);
  return nlohmann::json::parse(f);
}

TEST(Launch, RunsTheSimAndStopsEveryServiceCleanly) {
  const std::string dir = MakeTempDir("lamem-launch");
  ChildProcess launch(LaunchArgs(dir + "/run", 4), dir + "/launch.out");
  ASSERT_EQ(launch.Wait(std::chrono::seconds(240)), 0) << launch.ReadLog();
  const std::string out = launch.ReadLog();
  EXPECT_NE(out.find("UNTRAINED"), std::string::npos);
  EXPECT_NE(out.find("0 of 1 episodes incomplete"), std::string::npos) << out;
  auto report = ReadJson(dir + "/run/launch.json");
  EXPECT_EQ(report["sim_exit_status"], 0);
  ASSERT_EQ(report["services"].size(), 4u);
  for (const auto& s : report["services"]) {
    EXPECT_EQ(s["restarts"], 0) << s;
    EXPECT_EQ(s["stop_status"], 0) << s;  // exited by itself on SIGTERM
  }
  auto results = ReadJson(dir + "/run/results.json");
  ASSERT_EQ(results["episodes"].size(), 1u);
  EXPECT_EQ(results["episodes"][0]["steps"].size(), 4u);
  for (const char* log : {"encoder", "memory", "reasoner", "action-expert", "sim"}) {
    struct stat st;
    EXPECT_EQ(::stat((dir + "/run/" + log + ".log").c_str(), &st), 0) << log;
  }
}

// --memory-replicas 2: two memory processes of the one shard, each with its
// own store in the data dir, both caught up and stopped cleanly.
TEST(Launch, RunsTwoMemoryReplicas) {
  const std::string dir = MakeTempDir("lamem-launch");
  auto args = LaunchArgs(dir + "/run", 4);
  args.insert(args.end(), {"--memory-replicas", "2"});
  ChildProcess launch(args, dir + "/launch.out");
  ASSERT_EQ(launch.Wait(std::chrono::seconds(240)), 0) << launch.ReadLog();
  EXPECT_NE(launch.ReadLog().find("0 of 1 episodes incomplete"), std::string::npos) << launch.ReadLog();
  auto report = ReadJson(dir + "/run/launch.json");
  ASSERT_EQ(report["services"].size(), 5u);
  for (const auto& s : report["services"]) EXPECT_EQ(s["stop_status"], 0) << s;
  for (const char* store : {"vaults-shard0of1.db", "vaults-shard0of1-replica1.db"})
    EXPECT_TRUE(std::filesystem::exists(dir + "/run/memory/" + store)) << store;
  for (const char* log : {"memory-r0", "memory-r1"}) {
    std::ifstream f(dir + "/run/" + std::string(log) + ".log");
    const std::string text((std::istreambuf_iterator<char>(f)), std::istreambuf_iterator<char>());
    EXPECT_NE(text.find("event=caught_up"), std::string::npos) << log << ":\n" << text;
  }
}

// --client tabletop on the default checkpoint (what scripts/run.sh runs):
// lamem-eval drives the launched services through one episode of one task
// and the summary reports that task's success rate; the start-up line names the checkpoint.
TEST(Launch, TabletopClientReportsTaskSuccess) {
  const std::string dir = MakeTempDir("lamem-launch");
  std::vector<std::string> args = {"lamem-launch", "--checkpoint", DefaultCheckpoint(), "--client", "tabletop",
                                   "--episodes", "1", "--tasks", "hidden", "--domain",
                                   std::to_string(testing::ClaimTestDomain()), "--run-dir", dir + "/run"};
  ChildProcess launch(args, dir + "/launch.out");
  ASSERT_EQ(launch.Wait(std::chrono::seconds(240)), 0) << launch.ReadLog();
  const std::string out = launch.ReadLog();
  EXPECT_TRUE(std::regex_search(out, std::regex("tabletop: +task +memory +model"))) << out;
  // The start-up line names the checkpoint and its one-line summary, no recipe pointers.
  std::smatch line;
  ASSERT_TRUE(std::regex_search(out, line, std::regex("checkpoint [^\n]*tiny-tabletop \\(tiny-tabletop: TRAINED[^\n]*")))
      << out;
  EXPECT_EQ(line.str().find("training/"), std::string::npos) << line.str();
  // One contact sheet per task, and the summary says where.
  EXPECT_NE(out.find("pictures:   " + dir + "/run/sheets/"), std::string::npos) << out;
  EXPECT_TRUE(std::filesystem::exists(dir + "/run/sheets/model-hidden-1000000000.png")) << out;
  EXPECT_TRUE(std::regex_search(out, std::regex("hidden +yes +[01]/1 "))) << out;
  auto results = ReadJson(dir + "/run/results.json");
  const auto& hidden = results["policies"]["model"]["tasks"]["hidden"];
  EXPECT_EQ(hidden["episodes"], 1);
  ASSERT_EQ(hidden["episodes_detail"].size(), 1u);
  EXPECT_EQ(hidden["episodes_detail"][0]["errors"], 0);
  EXPECT_GT(hidden["episodes_detail"][0]["env_steps"], 0);
  EXPECT_EQ(ReadJson(dir + "/run/launch.json")["sim_exit_status"], 0);
}

// The pid a service logs with its ready event in `log`, or -1 after 60 s.
pid_t ReadyPid(const std::string& log, const std::string& service) {
  for (int i = 0; i < 1200; ++i) {
    std::ifstream f(log);
    std::string text((std::istreambuf_iterator<char>(f)), std::istreambuf_iterator<char>());
    std::smatch m;
    if (text.find("event=ready") != std::string::npos &&
        std::regex_search(text, m, std::regex(service + "\\[(\\d+)\\]")))
      return std::stoi(m[1]);
    std::this_thread::sleep_for(std::chrono::milliseconds(50));
  }
  return -1;
}

// Gone or a zombie (an orphan's reaper may be slow or absent in a container).
bool Exited(pid_t pid) {
  if (::kill(pid, 0) != 0) return true;
  std::ifstream f("/proc/" + std::to_string(pid) + "/stat");
  std::string stat((std::istreambuf_iterator<char>(f)), std::istreambuf_iterator<char>());
  const size_t close = stat.rfind(')');
  return close == std::string::npos || stat.substr(close + 2, 1) == "Z";
}

TEST(Launch, RestartsAServiceKilledWithSigkill) {
  const std::string dir = MakeTempDir("lamem-launch");
  ChildProcess launch(LaunchArgs(dir + "/run", 4), dir + "/launch.out");
  // Kill the first memory process as soon as it is ready; the sim waits for
  // the pipeline, so the run can only finish if the launcher restarts it.
  const pid_t pid = ReadyPid(dir + "/run/memory.log", "memory");
  ASSERT_GT(pid, 0) << "memory never became ready";
  ASSERT_EQ(::kill(pid, SIGKILL), 0);
  ASSERT_EQ(launch.Wait(std::chrono::seconds(240)), 0) << launch.ReadLog();
  EXPECT_NE(launch.ReadLog().find("memory killed by signal 9"), std::string::npos) << launch.ReadLog();
  auto report = ReadJson(dir + "/run/launch.json");
  for (const auto& s : report["services"]) EXPECT_EQ(s["restarts"], s["name"] == "memory" ? 1 : 0) << s;
}

// A launcher killed with SIGKILL runs no destructor; its services still stop
// (ChildProcess: PR_SET_PDEATHSIG), so nothing keeps serving on its domain.
TEST(Launch, ServicesDoNotOutliveALauncherKilledWithSigkill) {
  const std::string dir = MakeTempDir("lamem-launch");
  ChildProcess launch(LaunchArgs(dir + "/run", 100000), dir + "/launch.out");
  const pid_t pid = ReadyPid(dir + "/run/memory.log", "memory");
  ASSERT_GT(pid, 0) << "memory never became ready";
  EXPECT_FALSE(Exited(pid));
  launch.Kill9();
  bool exited = false;
  for (int i = 0; i < 300 && !exited; ++i) {
    exited = Exited(pid);
    std::this_thread::sleep_for(std::chrono::milliseconds(50));
  }
  EXPECT_TRUE(exited) << "memory (pid " << pid << ") outlived its launcher";
  if (!exited) ::kill(pid, SIGKILL);
}

TEST(Launch, GivesUpOnAServiceThatCannotStart) {
  const std::string dir = MakeTempDir("lamem-launch");
  ::mkdir((dir + "/data").c_str(), 0755);
  std::ofstream(dir + "/data/vaults-shard0of1.db") << "not a vault store, not even a database, only text....";
  auto args = LaunchArgs(dir + "/run", 4);
  args.insert(args.end(), {"--data-dir", dir + "/data", "--max-restarts", "1"});
  ChildProcess launch(args, dir + "/launch.out");
  EXPECT_EQ(launch.Wait(std::chrono::seconds(120)), 1);
  const std::string out = launch.ReadLog();
  EXPECT_NE(out.find("memory keeps failing"), std::string::npos) << out;
  EXPECT_NE(out.find("CORRUPT_DATA"), std::string::npos) << out;
  EXPECT_EQ(ReadJson(dir + "/run/launch.json")["services"][1]["restarts"], 1);
}

TEST(Launch, RejectsBadArgumentsBeforeStartingAnything) {
  const std::string dir = MakeTempDir("lamem-launch");
  auto args = LaunchArgs(dir + "/run", 4);
  args[2] = dir + "/no-such-checkpoint";
  ChildProcess bad_ckpt(args, dir + "/a.out");
  EXPECT_EQ(bad_ckpt.Wait(std::chrono::seconds(30)), 2);
  EXPECT_NE(bad_ckpt.ReadLog().find("config.json not found"), std::string::npos) << bad_ckpt.ReadLog();
  auto args2 = LaunchArgs(dir + "/run", 4);
  args2.insert(args2.end(), {"--vendor-of", "encoder=zeromq"});
  ChildProcess bad_vendor(args2, dir + "/b.out");
  EXPECT_EQ(bad_vendor.Wait(std::chrono::seconds(30)), 2);
  EXPECT_NE(bad_vendor.ReadLog().find("--vendor-of"), std::string::npos) << bad_vendor.ReadLog();
}

// lamem-eval --launch over a run dir whose memory store an earlier
// evaluation left behind: its episode ids would collide with the stored,
// ended episodes (every episode would fail with "episode has ended"), so
// it refuses before starting any service and leaves the store untouched.
TEST(Launch, EvalRefusesARunDirWithAnEarlierEvaluationsVaults) {
  const std::string dir = MakeTempDir("lamem-eval-reuse");
  std::filesystem::create_directories(dir + "/run/model/memory-data");
  { std::ofstream(dir + "/run/model/memory-data/episode-1.vault") << "earlier"; }
  std::vector<std::string> args = {"lamem-eval", "--launch", "--checkpoint", Checkpoint(), "--policies", "model",
                                   "--episodes", "1", "--tasks", "hidden", "--domain",
                                   std::to_string(testing::ClaimTestDomain()), "--run-dir", dir + "/run"};
  ChildProcess eval(args, dir + "/eval.out");
  EXPECT_EQ(eval.Wait(std::chrono::seconds(30)), 2);
  EXPECT_NE(eval.ReadLog().find("holds the vaults of an earlier evaluation"), std::string::npos) << eval.ReadLog();
  std::ifstream kept(dir + "/run/model/memory-data/episode-1.vault");
  std::string content;
  kept >> content;
  EXPECT_EQ(content, "earlier");
  EXPECT_FALSE(std::filesystem::exists(dir + "/run/model/lamem-memory.log")) << "no service was started";
}

// SIGTERM mid-run: lamem-eval finishes the episode in flight, writes the
// episodes that finished (counts over those, "interrupted": true) and exits
// 130. The scripted expert runs in-process, so no service is needed.
TEST(Launch, EvalWritesTheEpisodesThatFinishedOnSigterm) {
  const std::string dir = MakeTempDir("lamem-eval-term");
  ChildProcess eval({"lamem-eval", "--policies", "expert", "--tasks", "hidden", "--episodes", "100000", "--out",
                     dir + "/results.json"},
                    dir + "/eval.out");
  std::this_thread::sleep_for(std::chrono::seconds(2));
  eval.Signal(SIGTERM);
  ASSERT_EQ(eval.Wait(std::chrono::seconds(60)), 130) << eval.ReadLog();
  EXPECT_NE(eval.ReadLog().find("interrupted"), std::string::npos) << eval.ReadLog();
  auto r = ReadJson(dir + "/results.json");
  EXPECT_EQ(r["interrupted"], true);
  const auto& hidden = r["policies"]["expert"]["tasks"]["hidden"];
  const int ran = hidden["episodes"];
  EXPECT_GT(ran, 0);
  EXPECT_LT(ran, 100000);
  EXPECT_EQ(hidden["episodes_detail"].size(), static_cast<size_t>(ran));
  EXPECT_EQ(hidden["successes"], ran);  // the expert's ceiling, over the episodes that ran
  EXPECT_EQ(hidden["chosen"]["right"], ran);
}

// --handoff hands over to a pipeline policy; asked for the expert alone it
// is a usage error before anything runs.
TEST(Launch, EvalRefusesAHandoffToTheExpert) {
  const std::string dir = MakeTempDir("lamem-eval-handoff");
  ChildProcess eval({"lamem-eval", "--policies", "expert", "--handoff", "--episodes", "1"}, dir + "/eval.out");
  EXPECT_EQ(eval.Wait(std::chrono::seconds(30)), 2);
  EXPECT_NE(eval.ReadLog().find("--handoff hands over to a pipeline policy"), std::string::npos) << eval.ReadLog();
}

}  // namespace
}  // namespace lamem

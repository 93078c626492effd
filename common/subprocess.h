// ChildProcess: starts and supervises a real lamem executable (tests, bench, launcher).
//
// The child gets its own process group, a pipe on stdin (closed when the
// parent dies, so --stdin-exit children never outlive a crashed test), SIGTERM
// when the parent process dies (PR_SET_PDEATHSIG: a launcher or evaluator
// killed with SIGKILL leaves no service behind) and its stdout/stderr appended
// to a log file. Any thread may start a child: the fork runs on one
// process-lifetime thread, so a child outlives the thread that asked for it.
// WaitForLine() scans the log for a readiness marker. The destructor sends
// SIGTERM, then SIGKILL after a grace period. One ChildProcess is not
// thread-safe; one owner.
#pragma once

#include <sys/types.h>

#include <chrono>
#include <string>
#include <vector>

namespace lamem {

class ChildProcess {
 public:
  // argv[0] is resolved against $LAMEM_BIN_DIR when it has no '/'.
  ChildProcess(std::vector<std::string> argv, std::string log_path, std::vector<std::string> env = {});
  ~ChildProcess();
  ChildProcess(const ChildProcess&) = delete;
  ChildProcess& operator=(const ChildProcess&) = delete;

  pid_t pid() const { return pid_; }
  const std::string& log_path() const { return log_path_; }
  bool WaitForLine(const std::string& needle, std::chrono::milliseconds timeout) const;
  std::string ReadLog() const;
  bool Running();
  void Signal(int sig);
  // Waits for exit; returns the exit status (or 128+signal), -1 on timeout.
  int Wait(std::chrono::milliseconds timeout);
  void Kill9() { Signal(9); Wait(std::chrono::seconds(5)); }

 private:
  pid_t pid_ = -1;
  int stdin_fd_ = -1;
  int status_ = -1;
  std::string log_path_;
};

// A fresh directory under $TMPDIR for one test's logs and data.
std::string MakeTempDir(const std::string& prefix);
// $LAMEM_BIN_DIR, else the directory of the running executable.
std::string BinDir();

}  // namespace lamem

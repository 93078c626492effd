#include "common/subprocess.h"

#include <fcntl.h>
#include <sys/prctl.h>
#include <signal.h>
#include <sys/wait.h>
#include <unistd.h>

#include <condition_variable>
#include <cstdlib>
#include <deque>
#include <fstream>
#include <functional>
#include <future>
#include <mutex>
#include <sstream>
#include <stdexcept>
#include <thread>

namespace lamem {

namespace {

// PR_SET_PDEATHSIG fires when the *thread* that forked the child exits, not
// the process. A test or launcher that starts a service from a short-lived
// thread (a restart after a delay) would see it killed the moment that thread
// returns. So every fork runs on one thread that lives as long as the
// process; its death is the process's death. The state is leaked on purpose:
// the thread may still wait on it while static destructors run at exit.
class Spawner {
 public:
  static Spawner& Get() {
    static Spawner* s = new Spawner();
    return *s;
  }
  pid_t Run(std::function<pid_t()> fork_fn) {
    std::packaged_task<pid_t()> task(std::move(fork_fn));
    std::future<pid_t> pid = task.get_future();
    {
      std::lock_guard<std::mutex> lock(mu_);
      jobs_.push_back(std::move(task));
    }
    cv_.notify_one();
    return pid.get();
  }

 private:
  Spawner() { std::thread([this] { Loop(); }).detach(); }
  void Loop() {
    for (;;) {
      std::packaged_task<pid_t()> job;
      {
        std::unique_lock<std::mutex> lock(mu_);
        cv_.wait(lock, [this] { return !jobs_.empty(); });
        job = std::move(jobs_.front());
        jobs_.pop_front();
      }
      job();
    }
  }
  std::mutex mu_;
  std::condition_variable cv_;
  std::deque<std::packaged_task<pid_t()>> jobs_;
};

}  // namespace

std::string BinDir() {
  const char* d = std::getenv("LAMEM_BIN_DIR");
  if (d && *d) return d;
  // Default: where the running executable lives (all lamem binaries share bin/).
  char buf[4096];
  ssize_t n = ::readlink("/proc/self/exe", buf, sizeof buf - 1);
  if (n <= 0) return ".";
  std::string p(buf, static_cast<size_t>(n));
  return p.substr(0, p.rfind('/'));
}

std::string MakeTempDir(const std::string& prefix) {
  const char* t = std::getenv("TMPDIR");
  std::string tmpl = std::string(t && *t ? t : "/tmp") + "/" + prefix + "-XXXXXX";
  std::vector<char> buf(tmpl.begin(), tmpl.end());
  buf.push_back('\0');
  if (!::mkdtemp(buf.data())) throw std::runtime_error("mkdtemp failed for " + tmpl);
  return buf.data();
}

ChildProcess::ChildProcess(std::vector<std::string> argv, std::string log_path, std::vector<std::string> env)
    : log_path_(std::move(log_path)) {
  if (argv.empty()) throw std::invalid_argument("ChildProcess: empty argv");
  if (argv[0].find('/') == std::string::npos) argv[0] = BinDir() + "/" + argv[0];
  int in_pipe[2];
  if (::pipe2(in_pipe, O_CLOEXEC) != 0) throw std::runtime_error("pipe failed");
  int log_fd = ::open(log_path_.c_str(), O_CREAT | O_WRONLY | O_APPEND | O_CLOEXEC, 0644);
  if (log_fd < 0) throw std::runtime_error("cannot open log " + log_path_);
  const pid_t parent = ::getpid();
  // Everything the child touches is prepared here, before the fork.
  std::vector<char*> args;
  for (auto& a : argv) args.push_back(const_cast<char*>(a.c_str()));
  args.push_back(nullptr);
  pid_ = Spawner::Get().Run([&]() -> pid_t {
    const pid_t child = ::fork();
    if (child != 0) return child;
    // A parent killed without running its destructors (SIGKILL, a crash: a
    // launcher, lamem-eval or a test) must not leave services serving on its
    // DDS domain: the kernel sends SIGTERM when the forking thread (the
    // spawner, which lives as long as the parent) dies. If the parent died
    // before prctl took effect, give up at once.
    ::prctl(PR_SET_PDEATHSIG, SIGTERM);
    if (::getppid() != parent) ::_exit(127);
    ::setpgid(0, 0);
    ::dup2(in_pipe[0], 0);
    ::dup2(log_fd, 1);
    ::dup2(log_fd, 2);
    for (const auto& kv : env) ::putenv(const_cast<char*>(kv.c_str()));
    ::execv(args[0], args.data());
    ::_exit(127);
  });
  if (pid_ < 0) {
    ::close(in_pipe[0]);
    ::close(in_pipe[1]);
    ::close(log_fd);
    throw std::runtime_error("fork failed");
  }
  ::close(in_pipe[0]);
  ::close(log_fd);
  stdin_fd_ = in_pipe[1];
}

ChildProcess::~ChildProcess() {
  if (Running()) {
    Signal(SIGTERM);
    if (Wait(std::chrono::seconds(5)) == -1) {
      Signal(SIGKILL);
      Wait(std::chrono::seconds(5));
    }
  }
  if (stdin_fd_ >= 0) ::close(stdin_fd_);
}

std::string ChildProcess::ReadLog() const {
  std::ifstream f(log_path_);
  std::stringstream ss;
  ss << f.rdbuf();
  return ss.str();
}

bool ChildProcess::WaitForLine(const std::string& needle, std::chrono::milliseconds timeout) const {
  auto deadline = std::chrono::steady_clock::now() + timeout;
  while (std::chrono::steady_clock::now() < deadline) {
    if (ReadLog().find(needle) != std::string::npos) return true;
    std::this_thread::sleep_for(std::chrono::milliseconds(20));
  }
  return false;
}

bool ChildProcess::Running() {
  if (pid_ <= 0 || status_ != -1) return false;
  int st = 0;
  pid_t r = ::waitpid(pid_, &st, WNOHANG);
  if (r == pid_) {
    status_ = WIFEXITED(st) ? WEXITSTATUS(st) : 128 + WTERMSIG(st);
    return false;
  }
  return true;
}

void ChildProcess::Signal(int sig) {
  if (pid_ > 0 && status_ == -1) ::kill(pid_, sig);
}

int ChildProcess::Wait(std::chrono::milliseconds timeout) {
  auto deadline = std::chrono::steady_clock::now() + timeout;
  while (Running()) {
    if (std::chrono::steady_clock::now() >= deadline) return -1;
    std::this_thread::sleep_for(std::chrono::milliseconds(10));
  }
  return status_;
}

}  // namespace lamem

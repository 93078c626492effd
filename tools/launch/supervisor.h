// Supervisor: keeps a fixed set of lamem service processes running.
//
// Each service is a lamem::ChildProcess with its output appended to its own
// log file. Poll() notices a service that exited and restarts it after a
// backoff that doubles with each quick failure (first_backoff .. max_backoff);
// a run that lasted `stable` resets the backoff. A service that fails
// `max_quick_failures` times in a row is given up on: Poll() returns false
// and gave_up() names it (a startup error, e.g. a bad checkpoint, would
// otherwise restart forever). Every restart is announced through `say` and
// marked in the service's log. StopAll() sends SIGTERM to every service at
// once, then SIGKILL to those still running after the grace period.
// Not thread-safe: one owner thread calls every method.
#pragma once

#include <chrono>
#include <functional>
#include <memory>
#include <string>
#include <vector>

#include "common/subprocess.h"

namespace lamem::launch {

struct ServiceSpec {
  std::string name;               // "encoder", "memory-1", ...
  std::vector<std::string> argv;  // argv[0]: absolute path of the executable
  std::string log_path;
  std::vector<std::string> env;   // extra NAME=value entries
};

struct RestartPolicy {
  std::chrono::milliseconds first_backoff{500};
  std::chrono::milliseconds max_backoff{8000};
  std::chrono::seconds stable{30};
  int max_quick_failures = 6;
};

struct ServiceReport {
  std::string name;
  std::string log_path;
  int restarts = 0;
  int stop_status = -1;  // exit status at StopAll (0: clean SIGTERM exit; 128+n: killed by signal n)
};

class Supervisor {
 public:
  using Clock = std::chrono::steady_clock;

  Supervisor(std::vector<ServiceSpec> specs, RestartPolicy policy, std::function<void(const std::string&)> say);
  ~Supervisor();

  void StartAll();
  bool Poll();
  void StopAll(std::chrono::milliseconds grace);

  const std::string& gave_up() const { return gave_up_; }
  std::vector<ServiceReport> Reports() const;

 private:
  struct Service {
    ServiceSpec spec;
    std::unique_ptr<ChildProcess> child;
    Clock::time_point started, restart_at;
    std::chrono::milliseconds backoff{0};
    int restarts = 0, quick_failures = 0, stop_status = -1;
    bool waiting = false;  // dead, restart scheduled at restart_at
  };
  void Start(Service& s);

  std::vector<Service> services_;
  RestartPolicy policy_;
  std::function<void(const std::string&)> say_;
  std::string gave_up_;
};

}  // namespace lamem::launch

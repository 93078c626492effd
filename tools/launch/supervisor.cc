#include "tools/launch/supervisor.h"

#include <signal.h>

#include <algorithm>
#include <cstdio>
#include <fstream>

namespace lamem::launch {

namespace {

std::string DescribeStatus(int status) {
  if (status > 128) return "killed by signal " + std::to_string(status - 128);
  return "exit status " + std::to_string(status);
}

}  // namespace

Supervisor::Supervisor(std::vector<ServiceSpec> specs, RestartPolicy policy, std::function<void(const std::string&)> say)
    : policy_(policy), say_(std::move(say)) {
  for (auto& spec : specs) {
    Service s;
    s.spec = std::move(spec);
    s.backoff = policy_.first_backoff;
    services_.push_back(std::move(s));
  }
}

Supervisor::~Supervisor() { StopAll(std::chrono::seconds(5)); }

void Supervisor::Start(Service& s) {
  s.child = std::make_unique<ChildProcess>(s.spec.argv, s.spec.log_path, s.spec.env);
  s.started = Clock::now();
  s.waiting = false;
}

void Supervisor::StartAll() {
  for (auto& s : services_) Start(s);
}

bool Supervisor::Poll() {
  const auto now = Clock::now();
  for (auto& s : services_) {
    if (!s.child) continue;
    if (s.waiting) {
      if (now < s.restart_at) continue;
      ++s.restarts;
      std::ofstream(s.spec.log_path, std::ios::app) << "lamem-launch: restart " << s.restarts << " of " << s.spec.name
                                                    << "\n";
      Start(s);
      continue;
    }
    if (s.child->Running()) continue;
    const int status = s.child->Wait(std::chrono::milliseconds(0));
    const auto lived = std::chrono::duration_cast<std::chrono::milliseconds>(now - s.started);
    if (lived >= policy_.stable) {
      s.quick_failures = 0;
      s.backoff = policy_.first_backoff;
    }
    ++s.quick_failures;
    if (s.quick_failures > policy_.max_quick_failures) {
      gave_up_ = s.spec.name;
      say_(s.spec.name + " " + DescribeStatus(status) + " after " + std::to_string(lived.count()) + " ms; failed " +
           std::to_string(s.quick_failures) + " times in a row: giving up (see " + s.spec.log_path + ")");
      return false;
    }
    char line[256];
    std::snprintf(line, sizeof(line), "%s %s after %.1f s; restart %d in %.1f s", s.spec.name.c_str(),
                  DescribeStatus(status).c_str(), lived.count() / 1000.0, s.restarts + 1, s.backoff.count() / 1000.0);
    say_(line);
    s.waiting = true;
    s.restart_at = now + s.backoff;
    s.backoff = std::min(s.backoff * 2, policy_.max_backoff);
  }
  return true;
}

void Supervisor::StopAll(std::chrono::milliseconds grace) {
  // Signal everyone first so the services shut down in parallel.
  for (auto& s : services_) {
    if (s.child && !s.waiting) s.child->Signal(SIGTERM);
  }
  const auto deadline = Clock::now() + grace;
  for (auto& s : services_) {
    if (!s.child) continue;
    if (s.waiting) {
      s.stop_status = s.child->Wait(std::chrono::milliseconds(0));
    } else {
      auto left = std::chrono::duration_cast<std::chrono::milliseconds>(deadline - Clock::now());
      s.stop_status = s.child->Wait(std::max(left, std::chrono::milliseconds(0)));
      if (s.stop_status == -1) {
        say_(s.spec.name + " did not exit on SIGTERM within the grace period: SIGKILL");
        s.child->Signal(SIGKILL);
        s.stop_status = s.child->Wait(std::chrono::seconds(5));
      }
    }
    s.child.reset();
  }
}

std::vector<ServiceReport> Supervisor::Reports() const {
  std::vector<ServiceReport> out;
  for (const auto& s : services_) out.push_back({s.spec.name, s.spec.log_path, s.restarts, s.stop_status});
  return out;
}

}  // namespace lamem::launch

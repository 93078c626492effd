// Runtime: what every lamem service process shares.
//
// It owns the DDS participant, publishes this instance's Heartbeat once a
// second (ready flag, load, handled/error counts, model id, vendor) and turns
// a failed Status into a log line plus a ServiceError the caller can see.
// WaitForShutdown() blocks until SIGTERM or SIGINT, for a clean exit.
// Thread-safe: ReportError/CountHandled/SetReady may be called from any thread.
#pragma once

#include <atomic>
#include <condition_variable>
#include <cstdint>
#include <memory>
#include <mutex>
#include <string>
#include <thread>

#include "common/status.h"
#include "common/transport/transport.h"

namespace lamem::service {

struct RuntimeConfig {
  std::string service;   // "encoder", "memory", ...
  std::string model_id;  // checkpoint name, e.g. "tiny-untrained"
  transport::Options transport;
};

class Runtime {
 public:
  explicit Runtime(RuntimeConfig config);  // throws TransportError
  ~Runtime();

  transport::Participant& participant() { return *participant_; }
  const RuntimeConfig& config() const { return config_; }

  // Logs "ep=.. step=.. event=error code=.. msg=.." and publishes a ServiceError.
  void ReportError(int64_t episode, int32_t step, const Status& status);
  void CountHandled() { handled_.fetch_add(1, std::memory_order_relaxed); }
  void SetReady(bool ready) { ready_.store(ready); }
  void SetLoad(float load) { load_.store(load); }

  // Blocks until SIGTERM or SIGINT (handlers installed by the constructor).
  void WaitForShutdown();
  static bool StopRequested();

 private:
  void HeartbeatLoop();
  void PublishHeartbeat();

  RuntimeConfig config_;
  int64_t instance_id_;
  std::unique_ptr<transport::Participant> participant_;
  std::unique_ptr<transport::Writer<msg::Heartbeat>> heartbeat_;
  std::unique_ptr<transport::Writer<msg::ServiceError>> errors_;
  std::atomic<uint64_t> handled_{0}, errors_count_{0};
  std::atomic<bool> ready_{false};
  std::atomic<float> load_{0.0f};
  std::mutex mu_;
  std::condition_variable cv_;
  bool stop_ = false;
  std::thread heartbeat_thread_;
};

int64_t NowNs();

}  // namespace lamem::service

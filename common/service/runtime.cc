#include "common/service/runtime.h"

#include <signal.h>
#include <unistd.h>

#include <chrono>
#include <random>

#include "common/log.h"
#include "common/transport/topics.h"

namespace lamem::service {
namespace {
std::atomic<bool> g_stop{false};
void OnSignal(int) { g_stop.store(true); }
}  // namespace

int64_t NowNs() {
  return std::chrono::duration_cast<std::chrono::nanoseconds>(std::chrono::system_clock::now().time_since_epoch())
      .count();
}

Runtime::Runtime(RuntimeConfig config) : config_(std::move(config)) {
  // Handlers first: a SIGTERM during startup must still mean a clean exit.
  struct sigaction sa {};
  sa.sa_handler = OnSignal;
  sigaction(SIGTERM, &sa, nullptr);
  sigaction(SIGINT, &sa, nullptr);
  std::random_device rd;
  instance_id_ = (static_cast<int64_t>(rd()) << 31 ^ rd() ^ ::getpid()) & 0x7fffffffffffffffll;
  if (config_.transport.participant_name == "lamem") config_.transport.participant_name = "lamem-" + config_.service;
  participant_ = transport::Participant::Create(config_.transport);
  heartbeat_ = participant_->CreateWriter<msg::Heartbeat>(topics::kHeartbeat.name, topics::kHeartbeat.qos);
  errors_ = participant_->CreateWriter<msg::ServiceError>(topics::kServiceError.name, topics::kServiceError.qos);
  heartbeat_thread_ = std::thread([this] { HeartbeatLoop(); });
  log::Get()->info("event=start service={} vendor={} domain={} model={} instance={}", config_.service,
                   transport::VendorName(config_.transport.vendor), config_.transport.domain_id, config_.model_id,
                   instance_id_);
}

Runtime::~Runtime() {
  {
    std::lock_guard<std::mutex> lock(mu_);
    stop_ = true;
  }
  cv_.notify_all();
  if (heartbeat_thread_.joinable()) heartbeat_thread_.join();
  ready_ = false;
  PublishHeartbeat();  // last word: not ready
  log::Get()->info("event=stop service={} handled={} errors={}", config_.service, handled_.load(),
                   errors_count_.load());
}

void Runtime::ReportError(int64_t episode, int32_t step, const Status& status) {
  errors_count_.fetch_add(1, std::memory_order_relaxed);
  log::Event(spdlog::level::warn, episode, step, "error", "code={} msg=\"{}\"", ErrorCodeName(status.code()),
             status.message());
  msg::ServiceError e;
  e.episode_id = episode;
  e.step = step;
  e.stamp_ns = NowNs();
  e.stage = config_.service;
  e.code = static_cast<int32_t>(status.code());
  e.message = status.message();
  errors_->Write(e);
}

void Runtime::PublishHeartbeat() {
  msg::Heartbeat h;
  h.instance_id = instance_id_;
  h.stamp_ns = NowNs();
  h.service = config_.service;
  h.version = "0.1.0";
  h.model_id = config_.model_id;
  h.vendor = transport::VendorName(config_.transport.vendor);
  h.ready = ready_.load();
  h.load = load_.load();
  h.handled = handled_.load();
  h.errors = errors_count_.load();
  heartbeat_->Write(h);
}

void Runtime::HeartbeatLoop() {
  std::unique_lock<std::mutex> lock(mu_);
  while (!stop_) {
    lock.unlock();
    PublishHeartbeat();
    lock.lock();
    cv_.wait_for(lock, std::chrono::seconds(1), [&] { return stop_; });
  }
}

bool Runtime::StopRequested() { return g_stop.load(); }

void Runtime::WaitForShutdown() {
  while (!g_stop.load()) std::this_thread::sleep_for(std::chrono::milliseconds(50));
  log::Get()->info("event=shutdown_requested service={}", config_.service);
}

}  // namespace lamem::service

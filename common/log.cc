#include "common/log.h"

#include <cstdlib>
#include <mutex>

#include <spdlog/sinks/stdout_sinks.h>

namespace lamem::log {
namespace {
std::mutex g_mu;
std::shared_ptr<spdlog::logger> g_logger;
}  // namespace

void Init(const std::string& service, const std::string& level) {
  std::lock_guard<std::mutex> lock(g_mu);
  std::string lvl = level;
  if (lvl.empty()) {
    const char* env = std::getenv("LAMEM_LOG_LEVEL");
    lvl = env && *env ? env : "info";
  }
  auto logger = std::make_shared<spdlog::logger>(service, std::make_shared<spdlog::sinks::stderr_sink_mt>());
  logger->set_pattern("%Y-%m-%dT%H:%M:%S.%e %^%L%$ %n[%P] %v");
  logger->set_level(spdlog::level::from_str(lvl));
  logger->flush_on(spdlog::level::info);
  g_logger = std::move(logger);
}

std::shared_ptr<spdlog::logger> Get() {
  {
    std::lock_guard<std::mutex> lock(g_mu);
    if (g_logger) return g_logger;
  }
  Init("lamem");
  std::lock_guard<std::mutex> lock(g_mu);
  return g_logger;
}

}  // namespace lamem::log

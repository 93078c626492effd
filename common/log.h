// Logging for every lamem process: spdlog, one line per event, key=value.
//
// Lines about an episode carry it: use LogEvent(level, episode, step, "event", fmt, args...),
// which prefixes "ep=<id> step=<n> event=<name>". Process-wide events (startup,
// discovery) use the plain logger from Get().
// Level from Init(level) or the LAMEM_LOG_LEVEL env var (trace|debug|info|warn|error|off).
// Thread-safe (spdlog's _mt sinks).
#pragma once

#include <memory>
#include <string>
#include <utility>

#include <spdlog/spdlog.h>

namespace lamem::log {

// Creates the process logger named `service`, writing to stderr. An empty
// level reads LAMEM_LOG_LEVEL (default "info"). Safe to call more than once.
void Init(const std::string& service, const std::string& level = "");
std::shared_ptr<spdlog::logger> Get();

template <class... Args>
void Event(spdlog::level::level_enum lvl, int64_t episode, int32_t step, const char* event,
           spdlog::format_string_t<Args...> fmt, Args&&... args) {
  auto lg = Get();
  if (!lg->should_log(lvl)) return;
  lg->log(lvl, "ep={} step={} event={} {}", episode, step, event,
          fmt::format(fmt, std::forward<Args>(args)...));
}

}  // namespace lamem::log

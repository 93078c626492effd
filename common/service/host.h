// Helpers that keep each service's main() a thin wiring of its stage:
//  * Subscribe(): a reader whose callback only moves the sample onto the
//    service's WorkQueue, where `handler` runs on the worker thread; a
//    sample the full queue drops is answered with a ServiceError
//    (UNAVAILABLE: transient, the robot retries; its episode and step)
//    instead of vanishing;
//  * Ticker: posts `tick` to the queue every `period` (deadline checks);
//  * StartupFailed(): the one log line and exit code for a failed start.
// Thread-safety: as WorkQueue; a Ticker stops in its destructor.
#pragma once

#include <atomic>
#include <chrono>
#include <functional>
#include <memory>
#include <thread>
#include <type_traits>
#include <utility>

#include "common/log.h"
#include "common/service/runtime.h"
#include "common/service/work_queue.h"
#include "common/transport/topics.h"

namespace lamem::service {

// The step a message is about, or -1 for one without (EpisodeControl).
template <class T, class = void>
struct StepOf {
  static int32_t Get(const T&) { return -1; }
};
template <class T>
struct StepOf<T, std::void_t<decltype(std::declval<T>().step)>> {
  static int32_t Get(const T& m) { return m.step; }
};

template <class T, class F>
std::unique_ptr<transport::Reader<T>> Subscribe(Runtime& rt, WorkQueue& queue, const topics::TopicSpec& topic,
                                                F handler) {
  return rt.participant().CreateReader<T>(topic.name, topic.qos, [&rt, &queue, handler, name = topic.name](T&& m) {
    const int64_t episode = m.episode_id;
    const int32_t step = StepOf<T>::Get(m);
    auto sp = std::make_shared<T>(std::move(m));
    queue.Post([handler, sp] { handler(std::move(*sp)); },
               [&rt, episode, step, name] {
                 rt.ReportError(episode, step,
                                {ErrorCode::kUnavailable,
                                 std::string(name) + ": dropped, the " + rt.config().service +
                                     " service's request queue is full (overloaded); send it again later"});
               });
  });
}

class Ticker {
 public:
  Ticker(WorkQueue& queue, std::chrono::milliseconds period, std::function<void()> tick)
      : thread_([this, &queue, period, tick = std::move(tick)] {
          while (!stop_) {
            std::this_thread::sleep_for(period);
            queue.Post(tick);
          }
        }) {}
  ~Ticker() {
    stop_ = true;
    thread_.join();
  }

 private:
  std::atomic<bool> stop_{false};
  std::thread thread_;
};

inline int StartupFailed(const std::string& what) {
  log::Get()->critical("event=startup_failed what=\"{}\"", what);
  return 1;
}

}  // namespace lamem::service

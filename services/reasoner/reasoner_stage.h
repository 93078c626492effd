// ReasonerStage: the lamem-reasoner service's logic over the same
// Weaver::ForwardStep the model library (lamem/model.h) runs.
//
// Joins EncodedObservation(e, t) with MemoryTokens(e, t) (DDS delivers the two
// topics in any order), runs the weaver over S_t (eq. 9) and emits
// ActionTokens(e, t) carrying the request's seed. EncodedObservation's
// state_tokens must have the row count the checkpoint declares (1 with a
// state, 0 without), else the step fails with INVALID_ARGUMENT; the token
// goes into S_t right after X_t. A half that waits longer
// than `join_timeout` for its partner is dropped with DEADLINE_EXCEEDED
// naming what is missing. When the checkpoint switches both vaults off, no
// MemoryTokens are awaited. A repeated (e, t) is answered from a cache.
// Where the received MemoryTokens go is the checkpoint's MemoryConsumption
// (common/model/memory_consumption.h), validated against its ReadRows
// (common/model/memory_conditioning.h): the vaults it weaves go into S_t
// (eq. 9); when it conditions the action expert (the Table-4 ablations) the
// tensors travel on unchanged in ActionTokens.memory_short / memory_long,
// which are [0 x C] otherwise.
// Thread-safety: none; one worker thread.
#pragma once

#include <chrono>
#include <functional>
#include <map>
#include <memory>
#include <optional>

#include "common/messages.h"
#include "common/model/checkpoint.h"
#include "common/model/memory_consumption.h"
#include "common/service/step_cache.h"
#include "common/status.h"
#include "services/reasoner/weaver.h"

namespace lamem::reasoner {

class ReasonerStage {
 public:
  using Clock = std::chrono::steady_clock;
  using Emit = std::function<void(const msg::ActionTokens&)>;
  using Fail = std::function<void(int64_t episode, int32_t step, const Status&)>;

  static Status Create(const weights::Checkpoint& ckpt, std::chrono::milliseconds join_timeout, Emit emit,
                       Fail fail, std::unique_ptr<ReasonerStage>* out);

  void OnEncoded(msg::EncodedObservation&& e, Clock::time_point now = Clock::now());
  void OnMemory(msg::MemoryTokens&& m, Clock::time_point now = Clock::now());
  void Tick(Clock::time_point now = Clock::now());
  Status Warmup();  // one untimed forward (see EncoderStage::Warmup)
  void EndEpisode(int64_t episode_id);
  bool uses_memory() const { return uses_memory_; }

 private:
  using Key = std::pair<int64_t, int32_t>;
  struct Pending {
    std::optional<msg::EncodedObservation> encoded;
    std::optional<msg::MemoryTokens> memory;
    Clock::time_point deadline;
  };
  Status ValidateEncoded(const msg::EncodedObservation& e) const;
  Status ValidateMemory(const msg::MemoryTokens& m) const;
  void TryRun(const Key& key);

  ModelConfig config_;
  std::shared_ptr<const MemoryConsumption> memory_;  // from config_, at Create
  Weaver weaver_;
  bool uses_memory_ = true;
  std::chrono::milliseconds join_timeout_{3000};
  Emit emit_;
  Fail fail_;
  std::map<Key, Pending> pending_;
  service::StepCache<msg::ActionTokens> replies_{4};
  nn::Mat x_, prompt_, state_, m_short_, m_long_, z_;
};

}  // namespace lamem::reasoner

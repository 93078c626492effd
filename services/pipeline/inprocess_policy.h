// InProcessPolicy: the whole LaMem-VLA step in one process, through the very
// stage classes the four services run (EncoderStage, MemoryService,
// ReasonerStage, ActionExpertStage), called in the pipeline's order:
//   encode -> memory read -> weave/reason -> memory write -> DDIM.
// With the same checkpoint, inputs and seeds it gives the same ActionChunks
// as the distributed pipeline (tests/pipeline_test.cc checks that, for the
// Table-4 memory consumers policy_side / raw_retrieval too: their memory rows
// ride in ActionTokens.memory_short / memory_long exactly as on the wire),
// and it is the baseline of the pipeline-overhead benchmark.
// Vaults live in a VaultStore at `store_path` (":memory:" by default).
// Thread-safety: none; one caller thread.
#pragma once

#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "common/weights/checkpoint.h"
#include "services/action_expert/action_expert_stage.h"
#include "services/encoder/encoder_stage.h"
#include "services/memory/memory_service.h"
#include "services/reasoner/reasoner_stage.h"
#include "services/robot/robot_client.h"

namespace lamem::pipeline {

// Wall time of each stage in the last Query, milliseconds.
struct StageTimes {
  double encoder = 0, memory_read = 0, reasoner = 0, memory_write = 0, action_expert = 0;
  double total() const { return encoder + memory_read + reasoner + memory_write + action_expert; }
};

class InProcessPolicy : public robot::Policy, private memory::MemoryOutbox {
 public:
  static Status Create(const std::string& checkpoint_dir, const std::string& store_path,
                       std::unique_ptr<InProcessPolicy>* out);

  bool Query(const msg::Observation& obs, robot::StepRecord* out, std::vector<msg::ServiceError>* errors) override;
  void SendControl(int64_t episode_id, msg::EpisodeCommand command, int64_t seed,
                   const std::string& instruction) override;
  const StageTimes& last_times() const { return times_; }
  const std::string& model_id() const { return ckpt_->config.name; }

 private:
  InProcessPolicy() = default;
  void PublishTokens(const msg::MemoryTokens& m) override { memory_out_ = m; }
  void PublishVaultState(const msg::VaultState&) override {}
  void ReportError(int64_t episode, int32_t step, const Status& s) override;

  std::unique_ptr<weights::Checkpoint> ckpt_;
  std::unique_ptr<encoder::EncoderStage> encoder_;
  std::unique_ptr<memory::MemoryService> memory_;
  std::unique_ptr<reasoner::ReasonerStage> reasoner_;
  std::unique_ptr<action_expert::ActionExpertStage> expert_;
  std::optional<msg::MemoryTokens> memory_out_;
  std::optional<msg::ActionTokens> tokens_out_;
  std::vector<msg::ServiceError> errors_;
  StageTimes times_;
};

}  // namespace lamem::pipeline

// InProcessPolicy: a robot::Policy that runs the model in this process
// through the model library (lamem/model.h), no DDS: one lamem::Episode per
// episode id, opened by EpisodeControl start, reopened empty by reset,
// closed by end. With the same checkpoint, inputs and seeds it gives the
// same ActionChunks as the distributed pipeline (tests/pipeline_test.cc),
// and it is the baseline of the pipeline-overhead benchmark.
// A repeat of the last served step is answered with its chunk (as every
// service answers a retry); any other step than the next one, or a step of
// an episode never started, is refused with a ServiceError (stage
// "inprocess"). Thread-safety: none; one caller thread.
#pragma once

#include <map>
#include <optional>
#include <memory>
#include <string>
#include <vector>

#include "lamem/model.h"
#include "services/robot/robot_client.h"

namespace lamem::robot {

// The model's view of a wire Observation (image, its format and size, state, instruction).
Observation ToModelObservation(const msg::Observation& obs);

class InProcessPolicy : public Policy {
 public:
  static Status Create(const std::string& checkpoint_dir, std::unique_ptr<InProcessPolicy>* out);

  bool Query(const msg::Observation& obs, StepRecord* out, std::vector<msg::ServiceError>* errors) override;
  void SendControl(int64_t episode_id, msg::EpisodeCommand command, int64_t seed,
                   const std::string& instruction) override;
  // The parts' wall times of the last step (lamem::StepTimes).
  const StepTimes& last_times() const { return times_; }
  const std::string& model_id() const { return model_->id(); }
  Model& model() { return *model_; }

 private:
  struct Open {
    std::unique_ptr<Episode> episode;
    std::optional<msg::ActionChunk> last;  // the last served step's chunk (retries)
  };
  InProcessPolicy() = default;
  bool Fail(const msg::Observation& obs, const Status& s, std::vector<msg::ServiceError>* errors);

  std::unique_ptr<Model> model_;
  std::map<int64_t, Open> episodes_;
  StepTimes times_;
};

}  // namespace lamem::robot

// lamem::encoder::StateProjector: the robot's proprioceptive state as one
// token of S_t (docs/MODEL.md "State token"; eq. 9 extended):
//   q_norm = (q - mean) / std        (dataset_statistics.json, state_stats.h)
//   s_t    = W q_norm + b            [1 x C]
// W = state_projector.weight [C x S] (torch nn.Linear, out x in), b =
// state_projector.bias [C], S = the config's state.names.size(). Both keys
// exist iff S > 0: a config with a state and no projector, or a projector and
// no state, is a load error naming the key. With S = 0 there is no token
// ([0 x C]) and any reported state is ignored.
// Not thread-safe (owns scratch); one instance per serving thread.
#pragma once

#include <string>
#include <vector>

#include "common/model/config.h"
#include "common/nn/linear.h"
#include "services/encoder/state_stats.h"

namespace lamem::encoder {

class StateProjector {
 public:
  // st holds state_projector.* when c declares a state; statistics_path is
  // the checkpoint's dataset_statistics.json (read only when S > 0).
  nn::Status Load(const weights::SafeTensors& st, const ModelConfig& c, const std::string& statistics_path,
                  nn::GemmPrecision precision = nn::GemmPrecision::kF32);
  // q: Observation.state. S > 0: q must hold exactly S values, else
  // INVALID_ARGUMENT naming observation.state, both sizes and the declared
  // names; s_t becomes [1 x C]. S = 0: s_t becomes [0 x C], q is ignored.
  nn::Status Forward(const std::vector<float>& q, nn::Mat* s_t);

  int dim() const { return static_cast<int>(names_.size()); }
  const StateStats& stats() const { return stats_; }

 private:
  int hidden_ = 0;
  std::vector<std::string> names_;
  StateStats stats_;
  nn::Linear proj_;
  nn::Mat q_norm_;
};

}  // namespace lamem::encoder

// DDIM schedule (Song et al. 2021) over the squaredcos_cap_v2 betas
// (Nichol & Dhariwal 2021), epsilon prediction, eta = 0, as CogACT samples
// its action expert: T training steps, S evenly spaced inference steps
// (T=100, S=10: t = 90, 80, ..., 0). Immutable after Init: thread-safe.
#pragma once

#include <vector>

#include "common/nn/mat.h"
#include "common/nn/status.h"

namespace lamem::action_expert {

class DdimSchedule {
 public:
  nn::Status Init(int train_steps, int inference_steps);
  const std::vector<int>& timesteps() const { return timesteps_; }  // descending
  double alpha_bar(int t) const { return alpha_bar_[t]; }
  // One deterministic step i (timesteps()[i] -> the next, or to t = -1 with
  // alpha_bar 1): x0 = (x - sqrt(1 - a_t) eps) / sqrt(a_t);
  // x <- sqrt(a_prev) x0 + sqrt(1 - a_prev) eps. In place on x.
  void Step(int i, const nn::Mat& eps, nn::Mat* x) const;

 private:
  std::vector<double> alpha_bar_;
  std::vector<int> timesteps_;
};

}  // namespace lamem::action_expert

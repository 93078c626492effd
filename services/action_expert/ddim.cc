#include "services/action_expert/ddim.h"

#include <algorithm>
#include <cmath>

namespace lamem::action_expert {

nn::Status DdimSchedule::Init(int train_steps, int inference_steps) {
  if (train_steps <= 0 || inference_steps <= 0 || train_steps % inference_steps)
    return nn::InvalidArgumentError("DDIM: train_steps must be a positive multiple of inference_steps");
  auto f = [](double s) {
    const double c = std::cos((s + 0.008) / 1.008 * M_PI / 2);
    return c * c;
  };
  alpha_bar_.clear();
  double prod = 1.0;
  for (int i = 0; i < train_steps; ++i) {
    const double beta = std::min(1.0 - f(double(i + 1) / train_steps) / f(double(i) / train_steps), 0.999);
    prod *= 1.0 - beta;
    alpha_bar_.push_back(prod);
  }
  timesteps_.clear();
  const int stride = train_steps / inference_steps;
  for (int t = (inference_steps - 1) * stride; t >= 0; t -= stride) timesteps_.push_back(t);
  return nn::Status::Ok();
}

void DdimSchedule::Step(int i, const nn::Mat& eps, nn::Mat* x) const {
  const double a_t = alpha_bar_[timesteps_[i]];
  const double a_prev = i + 1 < static_cast<int>(timesteps_.size()) ? alpha_bar_[timesteps_[i + 1]] : 1.0;
  // Same float arithmetic as the reference: coefficients in double, rounded once.
  const float c_noise = static_cast<float>(std::sqrt(1.0 - a_t));
  const float c_inv = static_cast<float>(1.0 / std::sqrt(a_t));
  const float c_x0 = static_cast<float>(std::sqrt(a_prev));
  const float c_eps = static_cast<float>(std::sqrt(1.0 - a_prev));
  float* xd = x->data();
  const float* e = eps.data();
  for (size_t k = 0; k < x->size(); ++k) {
    const float x0 = (xd[k] - c_noise * e[k]) * c_inv;
    xd[k] = x0 * c_x0 + e[k] * c_eps;
  }
}

}  // namespace lamem::action_expert

#include "services/robot/ensembler.h"

#include <cmath>

namespace lamem::robot {
namespace {
float Cosine(const Action& a, const Action& b) {
  double dot = 0, na = 0, nb = 0;
  for (int i = 0; i < 7; ++i) {
    dot += double{a[i]} * b[i];
    na += double{a[i]} * a[i];
    nb += double{b[i]} * b[i];
  }
  if (na == 0 || nb == 0) return 0.f;
  return static_cast<float>(dot / std::sqrt(na * nb));
}
}  // namespace

Action ActionEnsembler::Step(const std::vector<Action>& chunk) {
  for (auto& e : history_) ++e.age;
  history_.push_back({chunk, 0});
  while (static_cast<int>(history_.size()) > max_chunks_) history_.pop_front();
  // Drop chunks whose horizon no longer covers the current time.
  while (!history_.empty() && history_.front().age >= static_cast<int>(history_.front().chunk.size())) {
    history_.pop_front();
  }
  const Action& now = chunk.front();
  Action out{};
  double wsum = 0;
  for (const auto& e : history_) {
    const Action& a = e.chunk[e.age];
    const double w = std::exp(alpha_ * Cosine(now, a));
    for (int i = 0; i < 7; ++i) out[i] += static_cast<float>(w * a[i]);
    wsum += w;
  }
  for (int i = 0; i < 7; ++i) out[i] = static_cast<float>(out[i] / wsum);
  return out;
}

}  // namespace lamem::robot

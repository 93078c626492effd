#include "services/tabletop/dataset_stats.h"

#include <algorithm>
#include <cmath>

namespace lamem::tabletop {

float Quantile(std::vector<float> v, double q) {
  if (v.empty()) return 0.f;
  std::sort(v.begin(), v.end());
  const double pos = q * static_cast<double>(v.size() - 1);
  const size_t lo = static_cast<size_t>(std::floor(pos));
  const size_t hi = std::min(lo + 1, v.size() - 1);
  return static_cast<float>(v[lo] + (pos - static_cast<double>(lo)) * (v[hi] - v[lo]));
}

nlohmann::json DatasetStatistics(const std::vector<DemoEpisode>& episodes, const std::string& name) {
  std::vector<std::vector<float>> dims(7);
  size_t transitions = 0;
  for (const auto& e : episodes) {
    for (const auto& s : e.steps) {
      if (s.in_intro) continue;
      for (int i = 0; i < 7; ++i) dims[i].push_back(s.action[i]);
      ++transitions;
    }
  }
  std::vector<float> q01, q99, mean, sd, mn, mx;
  for (const auto& d : dims) {
    q01.push_back(Quantile(d, 0.01));
    q99.push_back(Quantile(d, 0.99));
    double m = 0, m2 = 0;
    for (float v : d) m += v;
    m /= std::max<size_t>(1, d.size());
    for (float v : d) m2 += (v - m) * (v - m);
    mean.push_back(static_cast<float>(m));
    sd.push_back(static_cast<float>(std::sqrt(m2 / std::max<size_t>(1, d.size()))));
    mn.push_back(d.empty() ? 0.f : *std::min_element(d.begin(), d.end()));
    mx.push_back(d.empty() ? 0.f : *std::max_element(d.begin(), d.end()));
  }
  std::vector<bool> mask = {true, true, true, true, true, true, false};
  return {{name,
           {{"action", {{"q01", q01}, {"q99", q99}, {"mask", mask}, {"mean", mean}, {"std", sd}, {"min", mn}, {"max", mx}}},
            {"num_transitions", transitions},
            {"num_episodes", episodes.size()}}}};
}

}  // namespace lamem::tabletop

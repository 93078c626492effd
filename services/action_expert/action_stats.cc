#include "services/action_expert/action_stats.h"

#include <cmath>

#include "common/model/dataset_statistics.h"

namespace lamem::action_expert {

nn::Status LoadActionStats(const std::string& path, const std::string& key, int action_dim, ActionStats* out) {
  nlohmann::json ds;
  std::string k;
  LAMEM_RETURN_IF_ERROR(weights::FindDataset(path, key, &ds, &k));
  const auto& a = ds.is_object() && ds.contains("action") ? ds["action"] : nlohmann::json();
  ActionStats s;
  try {
    s.q01 = a.at("q01").get<std::vector<float>>();
    s.q99 = a.at("q99").get<std::vector<float>>();
    s.mask = a.contains("mask") ? a.at("mask").get<std::vector<bool>>() : std::vector<bool>(action_dim, true);
  } catch (const std::exception& e) {
    return nn::CorruptDataError(path + ": dataset '" + k + "' action q01/q99/mask: " + e.what());
  }
  if (static_cast<int>(s.q01.size()) != action_dim || static_cast<int>(s.q99.size()) != action_dim ||
      static_cast<int>(s.mask.size()) != action_dim)
    return nn::CorruptDataError(path + ": action statistics must have " + std::to_string(action_dim) + " entries");
  for (int i = 0; i < action_dim; ++i)
    if (!std::isfinite(s.q01[i]) || !std::isfinite(s.q99[i]) || s.q01[i] > s.q99[i])
      return nn::CorruptDataError(path + ": bad q01/q99 at dimension " + std::to_string(i));
  *out = std::move(s);
  return nn::Status::Ok();
}

nn::Status Unnormalize(const ActionStats& s, nn::Mat* x) {
  const int D = x->cols();
  if (D == 0 || s.q01.size() != static_cast<size_t>(D) || s.q99.size() != static_cast<size_t>(D) ||
      s.mask.size() != static_cast<size_t>(D))
    return nn::InvalidArgumentError("unnormalize: actions have " + std::to_string(D) + " dims, statistics " +
                                    std::to_string(s.q01.size()));
  for (int r = 0; r < x->rows(); ++r) {
    float* a = x->row(r);
    for (int i = 0; i < D; ++i) a[i] = std::fmin(1.f, std::fmax(-1.f, a[i]));
    a[D - 1] = a[D - 1] >= 0.5f ? 1.f : 0.f;
    for (int i = 0; i < D; ++i)
      if (s.mask[i]) a[i] = 0.5f * (a[i] + 1.f) * (s.q99[i] - s.q01[i]) + s.q01[i];
  }
  return nn::Status::Ok();
}

}  // namespace lamem::action_expert

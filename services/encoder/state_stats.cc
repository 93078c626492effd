#include "services/encoder/state_stats.h"

#include <cmath>

#include "common/model/dataset_statistics.h"

namespace lamem::encoder {

nn::Status LoadStateStats(const std::string& path, const std::string& key, int dim, StateStats* out) {
  nlohmann::json ds;
  std::string k;
  LAMEM_RETURN_IF_ERROR(weights::FindDataset(path, key, &ds, &k));
  const std::string where = path + ": dataset '" + k + "' state";
  if (!ds.is_object() || !ds.contains("state"))
    return nn::NotFoundError(where + ": missing (the config declares a state of " + std::to_string(dim) +
                             " values, so its mean and std are required)");
  const auto& s = ds["state"];
  StateStats st;
  try {
    st.mean = s.at("mean").get<std::vector<float>>();
    st.std = s.at("std").get<std::vector<float>>();
  } catch (const std::exception& e) {
    return nn::CorruptDataError(where + " mean/std: " + e.what());
  }
  if (static_cast<int>(st.mean.size()) != dim || static_cast<int>(st.std.size()) != dim)
    return nn::CorruptDataError(where + ": mean has " + std::to_string(st.mean.size()) + " and std " +
                                std::to_string(st.std.size()) + " entries, the config declares " +
                                std::to_string(dim));
  for (int i = 0; i < dim; ++i) {
    if (!std::isfinite(st.mean[i])) return nn::CorruptDataError(where + ".mean[" + std::to_string(i) + "] is not finite");
    // std = 0 would divide by zero; a constant state carries nothing to learn from.
    if (!std::isfinite(st.std[i]) || !(st.std[i] > 0))
      return nn::CorruptDataError(where + ".std[" + std::to_string(i) + "] must be finite and > 0, got " +
                                  std::to_string(st.std[i]));
  }
  *out = std::move(st);
  return nn::Status::Ok();
}

}  // namespace lamem::encoder

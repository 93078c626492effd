#include "services/encoder/state_stats.h"

#include <cmath>
#include <fstream>
#include <sstream>

#include <nlohmann/json.hpp>

namespace lamem::encoder {

nn::Status LoadStateStats(const std::string& path, const std::string& key, int dim, StateStats* out) {
  std::ifstream f(path);
  if (!f) return nn::NotFoundError("cannot read dataset statistics " + path);
  std::stringstream ss;
  ss << f.rdbuf();
  auto j = nlohmann::json::parse(ss.str(), nullptr, false);
  if (j.is_discarded() || !j.is_object() || j.empty())
    return nn::CorruptDataError(path + ": not a JSON object of datasets");
  std::string k = key;
  if (k.empty()) {
    if (j.size() != 1) return nn::InvalidArgumentError(path + ": several datasets, name one (unnorm key)");
    k = j.begin().key();
  }
  if (!j.contains(k)) return nn::NotFoundError(path + ": no dataset '" + k + "'");
  const std::string where = path + ": dataset '" + k + "' state";
  if (!j[k].is_object() || !j[k].contains("state"))
    return nn::NotFoundError(where + ": missing (the config declares a state of " + std::to_string(dim) +
                             " values, so its mean and std are required)");
  const auto& s = j[k]["state"];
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

#include "common/model/dataset_statistics.h"

#include <fstream>
#include <sstream>

namespace lamem::weights {

nn::Status FindDataset(const std::string& path, const std::string& key, nlohmann::json* dataset, std::string* name) {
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
  *dataset = std::move(j[k]);
  *name = k;
  return nn::Status::Ok();
}

}  // namespace lamem::weights

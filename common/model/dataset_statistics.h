// A checkpoint's dataset_statistics.json (OpenVLA / CogACT / LeRobot style):
//   {"<dataset>": {"action": {...}, "state": {...}, ...}}
// FindDataset reads the file and picks one dataset's object: `key`, or the
// only one when key is empty (several without a key is an error). The
// readers of its parts (action_expert/action_stats.h, encoder/state_stats.h)
// check their own fields. Errors name the file and dataset. Stateless:
// thread-safe.
#pragma once

#include <string>

#include <nlohmann/json.hpp>

#include "common/nn/status.h"

namespace lamem::weights {

// *dataset receives the dataset's JSON value, *name its key.
nn::Status FindDataset(const std::string& path, const std::string& key, nlohmann::json* dataset, std::string* name);

}  // namespace lamem::weights

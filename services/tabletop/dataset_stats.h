// Dataset statistics of recorded demonstrations in the checkpoint format the
// action expert reads (services/action_expert/action_stats.h):
//   {"<name>": {"action": {"q01", "q99", "mask", "mean", "std", "min", "max"},
//               "num_transitions", "num_episodes"}}
// q01/q99 are the 1st/99th percentiles per action dimension over every
// executed action (intro steps excluded: the arm ignores them); mask is true
// for the six continuous dimensions and false for the gripper (binary, not
// normalised). Pure functions; thread-safe.
#pragma once

#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "services/tabletop/recorder.h"

namespace lamem::tabletop {

nlohmann::json DatasetStatistics(const std::vector<DemoEpisode>& episodes, const std::string& name);
// Quantile with linear interpolation (numpy's default) of unsorted values.
float Quantile(std::vector<float> v, double q);

}  // namespace lamem::tabletop

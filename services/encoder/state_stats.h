// State normalisation statistics: the checkpoint's dataset_statistics.json,
// under its single dataset key next to "action" (action_stats.h reads that),
//   {"<dataset>": {"action": {...}, "state": {"mean": [S], "std": [S]}}}
// and q_norm = (q - mean) / std (docs/MODEL.md "State token").
// Required iff the config declares a state (S > 0). Plain value type:
// thread-compatible.
#pragma once

#include <string>
#include <vector>

#include "common/nn/status.h"

namespace lamem::encoder {

struct StateStats {
  std::vector<float> mean, std;
};

// Reads `key`'s state statistics (an empty key picks the only dataset; it is
// an error when there are several). Checks both vectors have `dim` finite
// entries and every std > 0; errors name the file, dataset and entry.
nn::Status LoadStateStats(const std::string& path, const std::string& key, int dim, StateStats* out);

}  // namespace lamem::encoder

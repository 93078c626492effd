// Action un-normalisation with dataset statistics (OpenVLA/CogACT
// dataset_statistics.json: {"<dataset>": {"action": {"q01", "q99", "mask", ...}}}).
// The action expert predicts actions normalised to [-1, 1]; the last
// dimension is the gripper. Plain value type: thread-compatible.
#pragma once

#include <string>
#include <vector>

#include "common/nn/mat.h"
#include "common/nn/status.h"

namespace lamem::action_expert {

struct ActionStats {
  std::vector<float> q01, q99;
  std::vector<bool> mask;  // true: un-normalise this dimension
};

// Reads `key`'s action statistics (an empty key picks the only dataset; it
// is an error when there are several). Checks every vector has action_dim
// finite entries and q01 <= q99.
nn::Status LoadActionStats(const std::string& path, const std::string& key, int action_dim, ActionStats* out);

// In place on x [horizon x action_dim]: clip to [-1, 1]; gripper (last dim)
// binarised (x >= 0.5 -> 1, else 0); a = 0.5 (x + 1)(q99 - q01) + q01 where mask.
// Fails (x untouched) when x's width is not the statistics' dimension.
nn::Status Unnormalize(const ActionStats& s, nn::Mat* x);

}  // namespace lamem::action_expert

// lamem::weights::Checkpoint: a model checkpoint directory (docs/MODEL.md):
// config.json, model.safetensors, tokenizer.model, dataset_statistics.json.
// OpenCheckpoint parses the config, maps and validates the weights file and
// checks the other files exist, so a service fails at startup with one
// clear Status. Immutable after opening: thread-safe to share.
#pragma once

#include <memory>
#include <string>

#include "common/model/config.h"
#include "common/nn/safetensors.h"

namespace lamem::weights {

struct Checkpoint {
  std::string dir;
  ModelConfig config;
  std::unique_ptr<SafeTensors> weights;
  std::string tokenizer_path;   // dir/tokenizer.model
  std::string statistics_path;  // dir/dataset_statistics.json
  // The name every service reports in its Heartbeat (config name, e.g. "tiny-untrained").
  std::string model_id() const { return config.name.empty() ? dir : config.name; }
};

nn::Status OpenCheckpoint(const std::string& dir, Checkpoint* out);

}  // namespace lamem::weights

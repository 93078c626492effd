// Checkpoint: a model directory as every service loads it.
//
//   <dir>/config.json              ModelConfig (common/config.h)
//   <dir>/model.safetensors        weights, names = the reference's state_dict keys
//   <dir>/tokenizer.model          SentencePiece model (the encoder)
//   <dir>/dataset_statistics.json  q01/q99/mask per action dim (the action expert)
// Open() reads the config and maps the weights; each stage then loads only
// the tensors of its own modules. model_id is the config's name (e.g.
// "tiny-untrained"), reported in every Heartbeat.
// Immutable after Open: thread-safe to share for reads.
#pragma once

#include <memory>
#include <string>

#include "common/config.h"
#include "common/status.h"
#include "common/weights/safetensors.h"

namespace lamem::service {

struct Checkpoint {
  std::string dir;
  std::string model_id;
  ModelConfig config;
  std::unique_ptr<weights::SafeTensors> weights;

  static Status Open(const std::string& dir, std::unique_ptr<Checkpoint>* out);
  std::string Path(const std::string& file) const { return dir + "/" + file; }
};

}  // namespace lamem::service

// Model::Parts: what a loaded lamem::Model holds (internal to lamem_model;
// users include lamem/model.h only). Each part is the model library of one
// stage, the very class that stage's service runs: ObservationEncoder
// (EncoderStage), MemoryModel (MemoryService), Weaver (ReasonerStage),
// ActionExpert and ActionStats (ActionExpertStage).
// Thread-safety: none; owned by one Model, used from its thread.
#pragma once

#include <memory>
#include <set>

#include "common/model/checkpoint.h"
#include "common/model/memory_consumption.h"
#include "lamem/model.h"
#include "services/action_expert/action_expert.h"
#include "services/action_expert/action_stats.h"
#include "services/encoder/observation_encoder.h"
#include "services/memory/memory_module.h"
#include "services/reasoner/weaver.h"

namespace lamem {

struct Model::Parts {
  weights::Checkpoint ckpt;
  std::string summary;
  std::unique_ptr<const MemoryConsumption> consumption;  // who consumes the memory read
  encoder::ObservationEncoder encoder;
  std::unique_ptr<memory::MemoryModel> memory;  // null when both vaults are off
  reasoner::Weaver weaver;
  action_expert::ActionExpert expert;
  action_expert::ActionStats stats;
  std::unique_ptr<VaultPersistence> vaults;  // null: in memory only
  std::set<int64_t> open;                    // ids of the open Episodes
  // Scratch shared by every episode (one thread).
  memory::MemoryReadout readout;
  nn::Mat unit, z, no_rows, actions;
};

}  // namespace lamem

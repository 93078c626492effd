// lamem/model.h: LaMem-VLA in your own process, the one header to include.
//
//   Model::Load(checkpoint_dir)  the engine: encoder, memory, weaver, action
//                                expert, from one checkpoint (docs/MODEL.md)
//   Model::OpenEpisode(id)       one episode: its short- and long-term vaults
//   Episode::Step(obs, seed)     encode -> memory read (eq. 6-8) -> weave
//                                (eq. 9) -> DDIM (eq. 10) -> memory write
//                                (eq. 3-5) -> the action chunk [H x 7]
//
// The same computation as the four services over DDS: for the same
// checkpoint, observations and seeds the chunks are byte-identical
// (tests/pipeline_test.cc). The services' stages run the same model parts.
// The vaults live in memory; a VaultPersistence makes them durable
// (OpenSqliteVaults: the memory service's SQLite store), and an episode
// opened again from it carries on where it stopped.
//
// Errors: every call returns a Status (common/status.h); bad input
// (an undecodable image, a state of the wrong size, a bad instruction) is
// INVALID_ARGUMENT / OUT_OF_RANGE / NON_FINITE naming the field, and a
// failed Step changes nothing: the same step may be tried again.
// Thread-safety: none. A Model and its Episodes are used from one thread;
// an Episode must not outlive its Model. Load another Model per thread.
#pragma once

#include <cstdint>
#include <memory>
#include <string>
#include <vector>

#include "common/status.h"

namespace lamem {

namespace memory {
struct StoredEpisode;  // services/memory/vault_store.h
}

// What the robot sees at one step.
struct Observation {
  enum class Format : uint8_t { kRawRgb8 = 0, kPng = 1, kJpeg = 2 };
  Format format = Format::kPng;
  std::vector<uint8_t> image;     // PNG / JPEG bytes, or height x width x 3 RGB8 rows
  uint32_t width = 0, height = 0;  // raw RGB8 only (PNG / JPEG carry their own)
  // The robot's proprioceptive vector as the checkpoint's config.json "state"
  // declares it (names and units); ignored when it declares none.
  std::vector<float> state;
  std::string instruction;  // UTF-8
};

// What the policy answers: `horizon` rows of `dim` values, row-major.
struct ActionChunk {
  enum class Representation : uint8_t { kDelta = 0, kAbsolute = 1 };  // config.json "action_space"
  int horizon = 0, dim = 0;
  std::vector<float> actions;
  Representation representation = Representation::kDelta;
  float at(int row, int col) const { return actions[static_cast<size_t>(row) * dim + col]; }
};

// Wall time of each part of the last Step, milliseconds.
struct StepTimes {
  double encoder = 0, memory_read = 0, reasoner = 0, memory_write = 0, action_expert = 0;
  double total() const { return encoder + memory_read + reasoner + memory_write + action_expert; }
};

// Where an episode's vaults are kept between steps and processes.
class VaultPersistence {
 public:
  virtual ~VaultPersistence() = default;
  // After each step's vault write, before Step returns; a failure undoes the write.
  virtual Status Save(const memory::StoredEpisode& episode) = 0;
  // `found` false (and OK) when the store holds no such episode.
  virtual Status Load(int64_t episode_id, memory::StoredEpisode* out, bool* found) = 0;
};
// The memory service's store (SQLite WAL + protobuf) at `path` (":memory:" too).
Status OpenSqliteVaults(const std::string& path, std::unique_ptr<VaultPersistence>* out);

class Episode;

class Model {
 public:
  // Opens checkpoint_dir (config.json, model.safetensors, tokenizer.model,
  // dataset_statistics.json). `vaults` null: episodes live in memory only.
  static Status Load(const std::string& checkpoint_dir, std::unique_ptr<Model>* out,
                     std::unique_ptr<VaultPersistence> vaults = nullptr);
  ~Model();

  // A new episode, or with a VaultPersistence holding `episode_id`, that
  // episode as stored (its next step follows the last one written).
  // DUPLICATE when `episode_id` is open already.
  Status OpenEpisode(int64_t episode_id, std::unique_ptr<Episode>* out);
  // One untimed step of every part, so the first real step does not pay
  // for first-touch page faults and oneDNN primitive creation.
  Status Warmup();

  const std::string& id() const;       // config.json "name"
  const std::string& summary() const;  // config.json "note" as one line (ModelConfig::Summary)
  bool uses_memory() const;            // memory.use_short or memory.use_long

  struct Parts;  // lamem/model_parts.h

 private:
  explicit Model(std::unique_ptr<Parts> parts);
  std::unique_ptr<Parts> parts_;
};

class Episode {
 public:
  ~Episode();  // forgets the episode's prompt; stored vaults stay stored
  // Step number steps(): encodes `obs`, reads the vaults (steps < t), weaves
  // S_t, samples the chunk from noise seeded by `seed`, un-normalises it and
  // writes step t into the vaults.
  Status Step(const Observation& obs, int64_t seed, ActionChunk* out);
  int64_t id() const { return id_; }
  int32_t steps() const { return next_step_; }  // steps served so far
  const StepTimes& last_times() const { return times_; }

 private:
  friend class Model;
  struct Memory;
  Episode(Model::Parts* parts, int64_t id);
  Model::Parts* parts_;
  int64_t id_;
  int32_t next_step_ = 0;
  std::string instruction_;  // the last step's (kept with the stored vaults)
  std::unique_ptr<Memory> memory_;
  StepTimes times_;
};

}  // namespace lamem

// Recorder: writes scripted-expert demonstrations in lamem's on-disk format
// (demo.proto, docs/DATA.md): "LMDEMO1\n", then per episode a little-endian
// uint32 length and a serialized pb::Episode with every step's image, the
// executed 7-DoF action, the 16-step chunk of actions that followed, the
// robot's reported state (observation_state), episode boundaries, task and
// seed. DemoReader reads the same files back.
// Not thread-safe; one writer per file.
#pragma once

#include <cstdio>
#include <memory>
#include <string>
#include <vector>

#include "common/status.h"
#include "services/robot/ensembler.h"
#include "services/tabletop/env.h"

namespace lamem::tabletop {

inline constexpr char kDemoMagic[9] = "LMDEMO1\n";

// Step.state (demo.proto): fingertip xyz, open, held, waypoint xyz, waypoint open.
inline constexpr int kStateDim = 9;
// Step.objects: per object kind, colour, u, v, x, y, top z, visible, held.
inline constexpr int kSceneObjectDim = 9;
// Step.pixels: fingertip u, v; waypoint u, v.
inline constexpr int kPixelsDim = 4;

struct DemoStep {
  cv::Mat rgb;  // RGB8
  std::vector<float> state;  // kStateDim values, or empty (files recorded before the field)
  std::vector<float> objects;  // kSceneObjectDim per object, or empty (older files)
  std::vector<float> pixels;   // kPixelsDim values, or empty (older files)
  // Environment::State() before the action (what the robot reports, the
  // policy's Observation.state), or empty (older files).
  std::vector<float> observation_state;
  robot::Action action{};
  std::vector<robot::Action> chunk;  // horizon rows
  bool in_intro = false;
  bool after_success = false;  // a step RecordExpert's `settle` added after the success
};

struct DemoEpisode {
  std::string task, instruction;
  uint64_t seed = 0, expert_seed = 0;
  int image_size = 0, horizon = 16;
  bool success = false;
  std::vector<DemoStep> steps;
};

// What a step records of the world before its action: the observation
// rendered at image_size and the state the robot reports with it
// (observation_state), in_intro, and the training-only state, objects and
// pixels (the expert's waypoint for this state included). Action and chunk
// are left empty for the caller.
DemoStep DescribeStep(const TabletopEnv& env, int image_size);

// Runs the expert closed loop (one action per step) on `env`, rendering
// every observation at image_size; chunk[k] of step t is the action of step
// t + k (a resting action past the end). After a success with an object
// still held (hidden's lifted cup), `settle` more steps (after_success) in
// which the expert goes on (TabletopEnv::Settle: it rises with what it
// holds): a demonstration that ends at the goal shows the state just before
// it once (hidden's raised cup: one frame in 20), so what to do there is
// barely taught; the steps after it show it again. Nothing is added where
// the goal was a release.
DemoEpisode RecordExpert(TabletopEnv& env, uint64_t expert_seed, int image_size, int horizon, int settle = 0);

class DemoWriter {
 public:
  static Status Open(const std::string& path, bool png, std::unique_ptr<DemoWriter>* out);
  ~DemoWriter();
  Status Write(const DemoEpisode& e);
  Status Close();

 private:
  DemoWriter() = default;
  std::FILE* f_ = nullptr;
  bool png_ = true;
  std::string path_;
};

// Reads every episode of a file (images decoded to RGB8).
Status ReadDemos(const std::string& path, std::vector<DemoEpisode>* out);

}  // namespace lamem::tabletop

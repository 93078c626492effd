// RobotClient: the robot side of the pipeline.
//
// Per episode it publishes EpisodeControl(start), then for every query t an
// Observation(e, t) rendered from the scene, with the environment's State()
// in Observation.state, waits for ActionChunk(e, t), executes it (the first k
// actions open-loop, or CogACT's adaptive ensemble) and finally publishes
// EpisodeControl(end). A chunk whose representation is absolute (the
// checkpoint's action_space) is ensembled as it comes (averaging targets is
// fine) and each executed action is converted to a delta against the state
// the environment reports at that moment (action_space.h):
// delta[0:3] = a[0:3] - State()[0:3], delta[3:6] = 0, gripper = a[6]; then
// Environment::Apply as for deltas (which still clamps each axis). A step with no chunk within the
// deadline is re-sent unchanged: every stage answers a repeated (e, t) with
// its first result, so a retry never corrupts a vault. A ServiceError for
// (e, t) with a permanent code ends the episode and is reported.
//
// Thread-safe for one RunEpisode() per episode id at a time; several threads
// may run different episodes through one client concurrently.
#pragma once

#include <chrono>
#include <condition_variable>
#include <cstdint>
#include <functional>
#include <map>
#include <memory>
#include <mutex>
#include <set>
#include <string>
#include <vector>

#include "common/messages.h"
#include "common/transport/transport.h"
#include "services/robot/ensembler.h"
#include "services/robot/environment.h"
#include "services/robot/scene.h"

namespace lamem::robot {

struct RobotClientConfig {
  int image_size = 112;
  std::chrono::milliseconds step_deadline{3000};
  int max_retries = 5;
  bool ensemble = true;      // false: open loop, execute the first `execute_steps` actions
  int execute_steps = 4;
  // Chunks the ensemble averages (the newest K). CogACT's own deployments
  // average few (action_ensemble_horizon 2-3), not the whole horizon: each
  // kept chunk was predicted from an older observation, so averaging 16
  // makes the newest observation count 1/16 and the arm lag (measured: one
  // memory-free checkpoint completed pick_place 11/50 with K = 2, 1/50 with
  // K = 16).
  int ensemble_chunks = 2;
  float ensemble_alpha = 0.1f;
};

struct StepRecord {
  int32_t step = 0;
  double latency_ms = 0;  // Observation sent -> ActionChunk received (last try)
  int retries = 0;
  msg::ActionChunk chunk;
};

struct EpisodeResult {
  int64_t episode_id = 0;
  std::string task;
  std::string instruction;
  bool completed = false;  // every query answered (or the environment finished first)
  bool success = false;    // the environment's success test at the end
  int env_steps = 0;       // actions executed
  std::vector<StepRecord> steps;
  std::vector<msg::ServiceError> errors;
};

// Per-query seed for the action expert's noise: a pure function of the
// episode's policy seed and the step, so reruns are reproducible.
int64_t StepSeed(int64_t policy_seed, int32_t step);

// Where a robot's queries go: the distributed pipeline (RobotClient) or the
// same model in one process (InProcessPolicy over lamem/model.h).
class Policy {
 public:
  virtual ~Policy() = default;
  // One step: false when no chunk came (errors, if given, receives why).
  // out->chunk.representation must say what the rows are (0 delta, the
  // default; 1 absolute: the checkpoint's action_space).
  virtual bool Query(const msg::Observation& obs, StepRecord* out, std::vector<msg::ServiceError>* errors) = 0;
  virtual void SendControl(int64_t episode_id, msg::EpisodeCommand command, int64_t seed,
                           const std::string& instruction) = 0;
};

// Optional per-episode hooks of RunEpisode.
struct EpisodeHooks {
  // Runs before each query (tests use it to crash and restart services).
  std::function<void(int32_t step)> before_step;
  // After each query's actions ran: the image the query saw and the actions
  // executed for it, as deltas (what Environment::Apply took, absolute targets
  // converted; actions the environment rejected left out) (the evaluator's
  // contact sheets, the recorder).
  std::function<void(int32_t step, const cv::Mat& rgb, const std::vector<Action>& executed)> after_step;
};

// Drives one episode of `env` through `policy`: start, one Observation per
// query (seeded by StepSeed), execute each chunk (ensemble or open loop),
// end. Stops early once env.Done(). Every Observation carries env.State().
// A chunk that is not [H x 7] float32, or has an unknown representation
// code, ends the episode with a ServiceError from stage "robot" in
// result.errors; an action the environment rejects (non-finite) is skipped
// and reported there. A chunk whose representation differs from the
// previous chunk's resets the ensemble (only chunks of one kind average).
EpisodeResult RunEpisode(Policy& policy, const RobotClientConfig& config, int64_t episode_id, Environment& env,
                         int64_t policy_seed, int num_queries, const EpisodeHooks& hooks = {});

// Drives one episode of the synthetic scene through `policy`: start, one
// Observation per query (seeded by StepSeed), execute each chunk (ensemble or
// open loop), end.
// `before_step`, if set, runs before each query (tests use it to crash and
// restart services mid-episode).
EpisodeResult RunEpisode(Policy& policy, const RobotClientConfig& config, int64_t episode_id, uint64_t scene_seed,
                         int64_t policy_seed, int num_queries,
                         const std::function<void(int32_t step)>& before_step = nullptr);

class RobotClient : public Policy {
 public:
  RobotClient(transport::Participant& participant, RobotClientConfig config);
  ~RobotClient();

  // Waits until every stage (encoder, memory, reasoner, action_expert) has a
  // ready Heartbeat and the data endpoints matched. False on timeout.
  bool WaitForPipeline(std::chrono::milliseconds timeout);
  std::set<std::string> ReadyServices();

  EpisodeResult RunEpisode(int64_t episode_id, uint64_t scene_seed, int64_t policy_seed, int num_queries,
                           const std::function<void(int32_t)>& before_step = nullptr) {
    return robot::RunEpisode(*this, config_, episode_id, scene_seed, policy_seed, num_queries, before_step);
  }

  // Publishes obs and waits for its chunk, re-sending after each deadline.
  bool Query(const msg::Observation& obs, StepRecord* out, std::vector<msg::ServiceError>* errors) override;
  void SendControl(int64_t episode_id, msg::EpisodeCommand command, int64_t seed,
                   const std::string& instruction) override;

 private:
  using Key = std::pair<int64_t, int32_t>;
  RobotClientConfig config_;
  std::unique_ptr<transport::Writer<msg::Observation>> observations_;
  std::unique_ptr<transport::Writer<msg::EpisodeControl>> control_;
  std::mutex mu_;
  std::condition_variable cv_;
  std::map<Key, msg::ActionChunk> chunks_;
  std::map<Key, std::vector<msg::ServiceError>> errors_;
  std::map<int64_t, std::pair<std::string, bool>> heartbeats_;  // instance -> (service, ready)
  std::unique_ptr<transport::Reader<msg::ActionChunk>> chunk_reader_;
  std::unique_ptr<transport::Reader<msg::ServiceError>> error_reader_;
  std::unique_ptr<transport::Reader<msg::Heartbeat>> heartbeat_reader_;
};

}  // namespace lamem::robot

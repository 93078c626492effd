// PipelineProcesses: the four lamem services as real child processes on this
// test's DDS domain (loopback only), each on a chosen vendor, with logs and
// the vault store in a fresh temp directory. Start() waits for nothing; use
// RobotClient::WaitForPipeline. Restart(name) kill -9s a service and starts
// it again with the same arguments. Not thread-safe.
#pragma once

#include <chrono>
#include <map>
#include <memory>
#include <string>
#include <vector>

#include "common/model/config.h"
#include "common/status.h"
#include "common/subprocess.h"
#include "common/transport/transport.h"
#include "services/robot/robot_client.h"

namespace lamem::testing {

struct ServiceSpec {
  std::string name;    // "encoder", "memory", "reasoner", "action_expert"
  std::string vendor;  // "fastdds" or "cyclone"
  std::vector<std::string> extra_args;
};

class PipelineProcesses {
 public:
  PipelineProcesses(uint32_t domain, std::string checkpoint, std::string dir);
  ~PipelineProcesses();

  static std::vector<ServiceSpec> AllOn(const std::string& vendor);
  void Start(const std::vector<ServiceSpec>& services);
  void Start(const ServiceSpec& s);
  void Kill9(const std::string& name);
  void Stop(const std::string& name);  // SIGTERM, wait
  ChildProcess* Get(const std::string& name) { return procs_.at(name).get(); }
  std::string Logs() const;  // every service's log, for failure messages
  const std::string& dir() const { return dir_; }

 private:
  uint32_t domain_;
  std::string checkpoint_, dir_;
  std::map<std::string, ServiceSpec> specs_;
  std::map<std::string, std::unique_ptr<ChildProcess>> procs_;
  std::map<std::string, int> starts_;
};

// The four services on `checkpoint` started as `services`, and a robot
// client on `client_vendor` that waited up to `wait` for every stage.
// ready() says whether they came up (else procs().Logs() says why).
class RunningPipeline {
 public:
  RunningPipeline(uint32_t domain, const std::string& checkpoint, const std::string& dir,
                  const std::vector<ServiceSpec>& services, const std::string& client_vendor,
                  const robot::RobotClientConfig& config, std::chrono::seconds wait = std::chrono::seconds(90));
  bool ready() const { return ready_; }
  robot::RobotClient& client() { return *client_; }
  PipelineProcesses& procs() { return procs_; }

 private:
  PipelineProcesses procs_;  // declared first: outlives the client
  std::unique_ptr<transport::Participant> participant_;
  std::unique_ptr<robot::RobotClient> client_;
  bool ready_ = false;
};

std::string TinyCheckpoint();  // $LAMEM_SOURCE_DIR/checkpoints/tiny-untrained

// Writes into `dst_dir` a checkpoint for another memory consumer derived
// from TinyCheckpoint(): its config with memory.consumer = `mode` (name
// "tiny-untrained-<mode>"), every tensor kept in F16 (raw_retrieval and
// weaver_raw: without condenser.*, as their exports), plus, for the Table-4
// ablations, seeded policy_memory.* weights (randomize_-like: embed
// N(0, 1/C), bias N(0, 0.02^2), positions N(0, 0.5^2)); tokenizer and
// statistics symlinked. Untrained: for pipeline identity checks only.
Status MakeConsumerCheckpoint(MemoryConsumer mode, const std::string& dst_dir);

// Writes into `dst_dir` TinyCheckpoint() reading a robot state: config with
// "state" [ee_x, ee_y, ee_z, gripper_width] (m) and, when `absolute`, an
// absolute "action_space" (name "tiny-untrained-state"); every tensor in F16
// plus seeded state_projector.{weight [C x 4] N(0, 1/4), bias N(0, 0.02^2)};
// dataset_statistics.json with a "state" {mean, std} next to "action";
// tokenizer symlinked. Untrained: for pipeline identity checks only.
Status MakeStateCheckpoint(bool absolute, const std::string& dst_dir);

}  // namespace lamem::testing

#include "services/robot/robot_client.h"

#include <cstring>

#include "common/log.h"
#include "common/status.h"
#include "common/transport/topics.h"
#include "services/robot/action_space.h"

namespace lamem::robot {
namespace {

using Clock = std::chrono::steady_clock;

int64_t NowNs() {
  return std::chrono::duration_cast<std::chrono::nanoseconds>(std::chrono::system_clock::now().time_since_epoch())
      .count();
}

// Errors worth retrying: the stage may recover (restart, late input).
bool Transient(int32_t code) {
  auto c = static_cast<ErrorCode>(code);
  return c == ErrorCode::kDeadlineExceeded || c == ErrorCode::kUnavailable || c == ErrorCode::kOutOfOrder;
}

}  // namespace

int64_t StepSeed(int64_t policy_seed, int32_t step) {
  uint64_t x = static_cast<uint64_t>(policy_seed) * 0x9e3779b97f4a7c15ull + static_cast<uint64_t>(step) + 1;
  x = (x ^ (x >> 30)) * 0xbf58476d1ce4e5b9ull;
  x = (x ^ (x >> 27)) * 0x94d049bb133111ebull;
  return static_cast<int64_t>((x ^ (x >> 31)) >> 1);
}

RobotClient::RobotClient(transport::Participant& p, RobotClientConfig config) : config_(config) {
  observations_ = p.CreateWriter<msg::Observation>(topics::kObservation.name, topics::kObservation.qos);
  control_ = p.CreateWriter<msg::EpisodeControl>(topics::kEpisodeControl.name, topics::kEpisodeControl.qos);
  chunk_reader_ = p.CreateReader<msg::ActionChunk>(topics::kActionChunk.name, topics::kActionChunk.qos,
                                                   [this](msg::ActionChunk&& c) {
                                                     std::lock_guard<std::mutex> lock(mu_);
                                                     chunks_[{c.episode_id, c.step}] = std::move(c);
                                                     cv_.notify_all();
                                                   });
  error_reader_ = p.CreateReader<msg::ServiceError>(topics::kServiceError.name, topics::kServiceError.qos,
                                                    [this](msg::ServiceError&& e) {
                                                      std::lock_guard<std::mutex> lock(mu_);
                                                      errors_[{e.episode_id, e.step}].push_back(std::move(e));
                                                      cv_.notify_all();
                                                    });
  heartbeat_reader_ = p.CreateReader<msg::Heartbeat>(topics::kHeartbeat.name, topics::kHeartbeat.qos,
                                                     [this](msg::Heartbeat&& h) {
                                                       std::lock_guard<std::mutex> lock(mu_);
                                                       heartbeats_[h.instance_id] = {h.service, h.ready};
                                                     });
}

RobotClient::~RobotClient() {
  // Readers first: their callbacks touch members below.
  chunk_reader_.reset();
  error_reader_.reset();
  heartbeat_reader_.reset();
}

std::set<std::string> RobotClient::ReadyServices() {
  std::lock_guard<std::mutex> lock(mu_);
  std::set<std::string> ready;
  for (const auto& [id, sr] : heartbeats_) if (sr.second) ready.insert(sr.first);
  return ready;
}

bool RobotClient::WaitForPipeline(std::chrono::milliseconds timeout) {
  return transport::PollUntil(
      [&] {
        auto r = ReadyServices();
        return r.count("encoder") && r.count("memory") && r.count("reasoner") && r.count("action_expert") &&
               observations_->MatchedReaders() >= 1 && chunk_reader_->MatchedWriters() >= 1;
      },
      timeout);
}

void RobotClient::SendControl(int64_t episode_id, msg::EpisodeCommand command, int64_t seed,
                              const std::string& instruction) {
  msg::EpisodeControl c;
  c.episode_id = episode_id;
  c.command = static_cast<uint8_t>(command);
  c.stamp_ns = NowNs();
  c.seed = seed;
  c.instruction = instruction;
  c.task = "synthetic";
  control_->Write(c);
}

bool RobotClient::Query(const msg::Observation& obs, StepRecord* out, std::vector<msg::ServiceError>* errors) {
  const Key key{obs.episode_id, obs.step};
  out->step = obs.step;
  for (int attempt = 0; attempt <= config_.max_retries; ++attempt) {
    auto t0 = Clock::now();
    observations_->Write(obs);
    std::unique_lock<std::mutex> lock(mu_);
    size_t seen_errors = errors_[key].size();
    bool permanent = false;
    bool got = cv_.wait_for(lock, config_.step_deadline, [&] {
      if (chunks_.count(key)) return true;
      auto& errs = errors_[key];
      for (size_t i = seen_errors; i < errs.size(); ++i) permanent |= !Transient(errs[i].code);
      return permanent;
    });
    auto& errs = errors_[key];
    if (errors) errors->insert(errors->end(), errs.begin() + static_cast<long>(seen_errors), errs.end());
    if (got && chunks_.count(key)) {
      out->latency_ms = std::chrono::duration<double, std::milli>(Clock::now() - t0).count();
      out->retries = attempt;
      out->chunk = std::move(chunks_[key]);
      chunks_.erase(key);
      errors_.erase(key);
      return true;
    }
    if (permanent) return false;
    log::Event(spdlog::level::warn, obs.episode_id, obs.step, "retry", "attempt={} deadline_ms={}", attempt + 1,
               config_.step_deadline.count());
  }
  return false;
}

EpisodeResult RunEpisode(Policy& policy, const RobotClientConfig& config, int64_t episode_id, uint64_t scene_seed,
                         int64_t policy_seed, int num_queries, const std::function<void(int32_t)>& before_step) {
  SyntheticScene scene(scene_seed);
  EpisodeHooks hooks;
  hooks.before_step = before_step;
  return RunEpisode(policy, config, episode_id, scene, policy_seed, num_queries, hooks);
}

namespace {
msg::ServiceError RobotError(int64_t episode, int32_t step, ErrorCode code, std::string message) {
  msg::ServiceError e;
  e.episode_id = episode;
  e.step = step;
  e.stamp_ns = NowNs();
  e.stage = "robot";
  e.code = static_cast<int32_t>(code);
  e.message = std::move(message);
  return e;
}
}  // namespace

EpisodeResult RunEpisode(Policy& policy, const RobotClientConfig& config, int64_t episode_id, Environment& env,
                         int64_t policy_seed, int num_queries, const EpisodeHooks& hooks) {
  EpisodeResult result;
  result.episode_id = episode_id;
  result.task = env.Task();
  result.instruction = env.Instruction();
  policy.SendControl(episode_id, msg::EpisodeCommand::kStart, policy_seed, result.instruction);
  ActionEnsembler ensembler(config.ensemble_chunks, config.ensemble_alpha);
  result.completed = true;
  // Runs one action of the chunk's representation: an absolute target becomes
  // a delta against the state the environment reports now, action by action
  // (action_space.h). *applied receives what Apply got.
  auto apply = [&](int32_t t, uint8_t representation, const Action& act, Action* applied) {
    Status s = ToDelta(representation, act, env.State(), applied);
    if (s.ok()) s = env.Apply(applied->data());
    if (!s.ok()) {
      log::Event(spdlog::level::warn, episode_id, t, "bad_action", "{}", s.message());
      result.errors.push_back(RobotError(episode_id, t, s.code(), "action rejected: " + s.message()));
      return false;
    }
    ++result.env_steps;
    return true;
  };
  // The ensembler averages chunks of one representation only: a policy that
  // switches (an expert's deltas mixed with a checkpoint's absolute targets)
  // starts a fresh ensemble rather than averaging the two.
  int last_representation = -1;
  for (int32_t t = 0; t < num_queries && !env.Done(); ++t) {
    if (hooks.before_step) hooks.before_step(t);
    cv::Mat rgb = env.Render(config.image_size);
    msg::Observation obs;
    obs.episode_id = episode_id;
    obs.step = t;
    obs.stamp_ns = NowNs();
    obs.seed = StepSeed(policy_seed, t);
    obs.instruction = result.instruction;
    obs.image_format = static_cast<uint8_t>(msg::ImageFormat::kRawRgb8);
    obs.width = static_cast<uint32_t>(rgb.cols);
    obs.height = static_cast<uint32_t>(rgb.rows);
    obs.image.assign(rgb.data, rgb.data + rgb.total() * rgb.elemSize());
    obs.state = env.State();
    StepRecord rec;
    if (!policy.Query(obs, &rec, &result.errors)) {
      log::Event(spdlog::level::err, episode_id, t, "step_failed", "errors={}", result.errors.size());
      result.completed = false;
      break;
    }
    // Execute: a chunk is [H x 7] float32 (validated before use).
    const Tensor& a = rec.chunk.actions;
    if (a.dtype != DType::kF32 || a.shape.size() != 2 || a.shape[1] != 7 || a.shape[0] == 0 || !a.ConsistentSize()) {
      log::Event(spdlog::level::err, episode_id, t, "bad_chunk", "shape={}", a.ShapeString());
      result.errors.push_back(RobotError(episode_id, t, ErrorCode::kInvalidArgument,
                                         "action chunk must be [H x 7] float32, got " + a.ShapeString()));
      result.completed = false;
      break;
    }
    const uint8_t representation = rec.chunk.representation;
    if (Status s = CheckRepresentation(representation); !s.ok()) {
      log::Event(spdlog::level::err, episode_id, t, "bad_chunk", "{}", s.message());
      result.errors.push_back(RobotError(episode_id, t, s.code(), "action chunk " + s.message()));
      result.completed = false;
      break;
    }
    if (last_representation >= 0 && last_representation != representation) ensembler.Reset();
    last_representation = representation;
    std::vector<Action> chunk(a.shape[0]);
    for (size_t i = 0; i < chunk.size(); ++i) std::memcpy(chunk[i].data(), a.f32() + 7 * i, sizeof(Action));
    std::vector<Action> planned;
    if (config.ensemble) {
      planned.push_back(ensembler.Step(chunk));  // absolute targets average like deltas; converted below
    } else {
      planned.assign(chunk.begin(), chunk.begin() + std::min<int>(config.execute_steps, static_cast<int>(chunk.size())));
    }
    std::vector<Action> executed;
    for (size_t i = 0; i < planned.size() && !env.Done(); ++i) {
      Action applied{};
      if (apply(t, representation, planned[i], &applied)) executed.push_back(applied);
    }
    if (hooks.after_step) hooks.after_step(t, rgb, executed);
    result.steps.push_back(std::move(rec));
  }
  result.success = env.Success();
  policy.SendControl(episode_id, msg::EpisodeCommand::kEnd, policy_seed, result.instruction);
  return result;
}

}  // namespace lamem::robot

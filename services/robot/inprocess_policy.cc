#include "services/robot/inprocess_policy.h"

#include <chrono>
#include <cstring>

namespace lamem::robot {

Observation ToModelObservation(const msg::Observation& obs) {
  Observation in;
  in.format = static_cast<Observation::Format>(obs.image_format);
  in.image = obs.image;
  in.width = obs.width;
  in.height = obs.height;
  in.state = obs.state;
  in.instruction = obs.instruction;
  return in;
}

Status InProcessPolicy::Create(const std::string& checkpoint_dir, std::unique_ptr<InProcessPolicy>* out) {
  std::unique_ptr<InProcessPolicy> p(new InProcessPolicy());
  LAMEM_RETURN_IF_ERROR(Model::Load(checkpoint_dir, &p->model_));
  *out = std::move(p);
  return Status::Ok();
}

bool InProcessPolicy::Fail(const msg::Observation& obs, const Status& s, std::vector<msg::ServiceError>* errors) {
  if (errors) {
    msg::ServiceError e;
    e.episode_id = obs.episode_id;
    e.step = obs.step;
    e.stage = "inprocess";
    e.code = static_cast<int32_t>(s.code());
    e.message = s.message();
    errors->push_back(std::move(e));
  }
  return false;
}

void InProcessPolicy::SendControl(int64_t episode_id, msg::EpisodeCommand command, int64_t seed,
                                  const std::string& instruction) {
  switch (command) {
    case msg::EpisodeCommand::kStart:
      if (episodes_.count(episode_id)) return;  // a replayed start never resets (as the memory service)
      break;
    case msg::EpisodeCommand::kReset:
      if (!episodes_.count(episode_id)) return;
      episodes_.erase(episode_id);
      break;
    case msg::EpisodeCommand::kEnd:
      episodes_.erase(episode_id);
      return;
    default:
      return;  // an unknown command changes nothing
  }
  Open o;
  if (model_->OpenEpisode(episode_id, &o.episode).ok()) episodes_[episode_id] = std::move(o);
}

bool InProcessPolicy::Query(const msg::Observation& obs, StepRecord* out, std::vector<msg::ServiceError>* errors) {
  auto it = episodes_.find(obs.episode_id);
  if (it == episodes_.end()) return Fail(obs, {ErrorCode::kUnknownEpisode, "episode never started"}, errors);
  Open& o = it->second;
  if (o.last && o.last->step == obs.step) {  // a retry: the first answer again
    out->step = obs.step;
    out->latency_ms = 0;
    out->retries = 0;
    out->chunk = *o.last;
    return true;
  }
  if (obs.step != o.episode->steps()) {
    return Fail(obs, {obs.step < o.episode->steps() ? ErrorCode::kDuplicate : ErrorCode::kOutOfOrder,
                      "step " + std::to_string(obs.step) + ": the next step is " +
                          std::to_string(o.episode->steps())},
                errors);
  }
  ActionChunk chunk;
  if (Status s = o.episode->Step(ToModelObservation(obs), obs.seed, &chunk); !s.ok()) return Fail(obs, s, errors);
  times_ = o.episode->last_times();
  msg::ActionChunk c;
  c.episode_id = obs.episode_id;
  c.step = obs.step;
  c.stamp_ns = obs.stamp_ns;
  c.actions = Tensor::Zeros(DType::kF32, {static_cast<uint32_t>(chunk.horizon), static_cast<uint32_t>(chunk.dim)});
  std::memcpy(c.actions.data.data(), chunk.actions.data(), chunk.actions.size() * sizeof(float));
  c.representation = static_cast<uint8_t>(chunk.representation);
  o.last = c;
  out->step = obs.step;
  out->latency_ms = times_.total();
  out->retries = 0;
  out->chunk = std::move(c);
  return true;
}

}  // namespace lamem::robot

#include "common/transport/fastdds/fastdds_convert.h"

#include <utility>

namespace lamem::transport::fastdds {

// The dtype travels as its raw code: an unknown code survives the trip and is
// rejected by the receiver's validation, not silently remapped here.
void ToWire(const Tensor& m, wire::Tensor* w) {
  w->dtype(static_cast<uint8_t>(m.dtype));
  w->shape(m.shape);
  w->data(m.data);
}
void FromWire(wire::Tensor&& w, Tensor* m) {
  m->dtype = static_cast<DType>(w.dtype());
  m->shape = std::move(w.shape());
  m->data = std::move(w.data());
}

void ToWire(const msg::Observation& m, wire::Observation* w) {
  w->episode_id(m.episode_id);
  w->step(m.step);
  w->stamp_ns(m.stamp_ns);
  w->seed(m.seed);
  w->instruction(m.instruction);
  w->image_format(m.image_format);
  w->width(m.width);
  w->height(m.height);
  w->image(m.image);
  w->state(m.state);
}
void FromWire(wire::Observation&& w, msg::Observation* m) {
  m->episode_id = w.episode_id();
  m->step = w.step();
  m->stamp_ns = w.stamp_ns();
  m->seed = w.seed();
  m->instruction = std::move(w.instruction());
  m->image_format = w.image_format();
  m->width = w.width();
  m->height = w.height();
  m->image = std::move(w.image());
  m->state = std::move(w.state());
}

void ToWire(const msg::EncodedObservation& m, wire::EncodedObservation* w) {
  w->episode_id(m.episode_id);
  w->step(m.step);
  w->stamp_ns(m.stamp_ns);
  w->seed(m.seed);
  ToWire(m.visual_tokens, &w->visual_tokens());
  ToWire(m.instruction_tokens, &w->instruction_tokens());
  ToWire(m.state_tokens, &w->state_tokens());
}
void FromWire(wire::EncodedObservation&& w, msg::EncodedObservation* m) {
  m->episode_id = w.episode_id();
  m->step = w.step();
  m->stamp_ns = w.stamp_ns();
  m->seed = w.seed();
  FromWire(std::move(w.visual_tokens()), &m->visual_tokens);
  FromWire(std::move(w.instruction_tokens()), &m->instruction_tokens);
  FromWire(std::move(w.state_tokens()), &m->state_tokens);
}

void ToWire(const msg::RetrievalTrace& m, wire::RetrievalTrace* w) {
  w->short_unit_ids(m.short_unit_ids);
  w->short_scores(m.short_scores);
  w->long_unit_ids(m.long_unit_ids);
  w->long_scores(m.long_scores);
  w->short_vault_size(m.short_vault_size);
  w->long_vault_size(m.long_vault_size);
}
void FromWire(wire::RetrievalTrace&& w, msg::RetrievalTrace* m) {
  m->short_unit_ids = std::move(w.short_unit_ids());
  m->short_scores = std::move(w.short_scores());
  m->long_unit_ids = std::move(w.long_unit_ids());
  m->long_scores = std::move(w.long_scores());
  m->short_vault_size = w.short_vault_size();
  m->long_vault_size = w.long_vault_size();
}

void ToWire(const msg::MemoryTokens& m, wire::MemoryTokens* w) {
  w->episode_id(m.episode_id);
  w->step(m.step);
  w->stamp_ns(m.stamp_ns);
  ToWire(m.memory_short, &w->memory_short());
  ToWire(m.memory_long, &w->memory_long());
  ToWire(m.trace, &w->trace());
}
void FromWire(wire::MemoryTokens&& w, msg::MemoryTokens* m) {
  m->episode_id = w.episode_id();
  m->step = w.step();
  m->stamp_ns = w.stamp_ns();
  FromWire(std::move(w.memory_short()), &m->memory_short);
  FromWire(std::move(w.memory_long()), &m->memory_long);
  FromWire(std::move(w.trace()), &m->trace);
}

void ToWire(const msg::ActionTokens& m, wire::ActionTokens* w) {
  w->episode_id(m.episode_id);
  w->step(m.step);
  w->stamp_ns(m.stamp_ns);
  w->seed(m.seed);
  ToWire(m.action_tokens, &w->action_tokens());
  ToWire(m.memory_short, &w->memory_short());
  ToWire(m.memory_long, &w->memory_long());
}
void FromWire(wire::ActionTokens&& w, msg::ActionTokens* m) {
  m->episode_id = w.episode_id();
  m->step = w.step();
  m->stamp_ns = w.stamp_ns();
  m->seed = w.seed();
  FromWire(std::move(w.action_tokens()), &m->action_tokens);
  FromWire(std::move(w.memory_short()), &m->memory_short);
  FromWire(std::move(w.memory_long()), &m->memory_long);
}

void ToWire(const msg::ActionChunk& m, wire::ActionChunk* w) {
  w->episode_id(m.episode_id);
  w->step(m.step);
  w->stamp_ns(m.stamp_ns);
  ToWire(m.actions, &w->actions());
  w->representation(m.representation);
}
void FromWire(wire::ActionChunk&& w, msg::ActionChunk* m) {
  m->episode_id = w.episode_id();
  m->step = w.step();
  m->stamp_ns = w.stamp_ns();
  FromWire(std::move(w.actions()), &m->actions);
  // Kept raw, like dtype: an unknown code is the receiver's to reject.
  m->representation = w.representation();
}

void ToWire(const msg::EpisodeControl& m, wire::EpisodeControl* w) {
  w->episode_id(m.episode_id);
  w->command(m.command);
  w->stamp_ns(m.stamp_ns);
  w->seed(m.seed);
  w->instruction(m.instruction);
  w->task(m.task);
}
void FromWire(wire::EpisodeControl&& w, msg::EpisodeControl* m) {
  m->episode_id = w.episode_id();
  m->command = w.command();
  m->stamp_ns = w.stamp_ns();
  m->seed = w.seed();
  m->instruction = std::move(w.instruction());
  m->task = std::move(w.task());
}

void ToWire(const msg::ServiceError& m, wire::ServiceError* w) {
  w->episode_id(m.episode_id);
  w->step(m.step);
  w->stamp_ns(m.stamp_ns);
  w->stage(m.stage);
  w->code(m.code);
  w->message(m.message);
}
void FromWire(wire::ServiceError&& w, msg::ServiceError* m) {
  m->episode_id = w.episode_id();
  m->step = w.step();
  m->stamp_ns = w.stamp_ns();
  m->stage = std::move(w.stage());
  m->code = w.code();
  m->message = std::move(w.message());
}

void ToWire(const msg::VaultUnitInfo& m, wire::VaultUnitInfo* w) {
  w->unit_id(m.unit_id);
  w->first_step(m.first_step);
  w->last_step(m.last_step);
  w->merged_count(m.merged_count);
  w->next_key_cosine(m.next_key_cosine);
}
void FromWire(wire::VaultUnitInfo&& w, msg::VaultUnitInfo* m) {
  m->unit_id = w.unit_id();
  m->first_step = w.first_step();
  m->last_step = w.last_step();
  m->merged_count = w.merged_count();
  m->next_key_cosine = w.next_key_cosine();
}

namespace {
void UnitsToWire(const std::vector<msg::VaultUnitInfo>& m, std::vector<wire::VaultUnitInfo>* w) {
  w->resize(m.size());
  for (size_t i = 0; i < m.size(); ++i) ToWire(m[i], &(*w)[i]);
}
void UnitsFromWire(std::vector<wire::VaultUnitInfo>&& w, std::vector<msg::VaultUnitInfo>* m) {
  m->resize(w.size());
  for (size_t i = 0; i < w.size(); ++i) FromWire(std::move(w[i]), &(*m)[i]);
}
}  // namespace

void ToWire(const msg::VaultState& m, wire::VaultState* w) {
  w->episode_id(m.episode_id);
  w->last_step(m.last_step);
  w->stamp_ns(m.stamp_ns);
  w->capacity(m.capacity);
  w->short_merges(m.short_merges);
  w->long_merges(m.long_merges);
  UnitsToWire(m.short_units, &w->short_units());
  UnitsToWire(m.long_units, &w->long_units());
  w->open(m.open);
}
void FromWire(wire::VaultState&& w, msg::VaultState* m) {
  m->episode_id = w.episode_id();
  m->last_step = w.last_step();
  m->stamp_ns = w.stamp_ns();
  m->capacity = w.capacity();
  m->short_merges = w.short_merges();
  m->long_merges = w.long_merges();
  UnitsFromWire(std::move(w.short_units()), &m->short_units);
  UnitsFromWire(std::move(w.long_units()), &m->long_units);
  m->open = w.open();
}

void ToWire(const msg::Heartbeat& m, wire::Heartbeat* w) {
  w->instance_id(m.instance_id);
  w->stamp_ns(m.stamp_ns);
  w->service(m.service);
  w->version(m.version);
  w->model_id(m.model_id);
  w->vendor(m.vendor);
  w->ready(m.ready);
  w->load(m.load);
  w->handled(m.handled);
  w->errors(m.errors);
}
void FromWire(wire::Heartbeat&& w, msg::Heartbeat* m) {
  m->instance_id = w.instance_id();
  m->stamp_ns = w.stamp_ns();
  m->service = std::move(w.service());
  m->version = std::move(w.version());
  m->model_id = std::move(w.model_id());
  m->vendor = std::move(w.vendor());
  m->ready = w.ready();
  m->load = w.load();
  m->handled = w.handled();
  m->errors = w.errors();
}

}  // namespace lamem::transport::fastdds

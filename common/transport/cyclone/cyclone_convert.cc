#include "common/transport/cyclone/cyclone_convert.h"

#include <cstddef>
#include <limits>
#include <stdexcept>
#include <string>
#include <type_traits>
#include <vector>

namespace lamem::transport::cyclone {
namespace {

// msg::VaultUnitInfo and its wire struct are both five 4-byte fields in IDL
// order, so a vector of one is borrowed as a sequence of the other.
static_assert(std::is_standard_layout_v<msg::VaultUnitInfo>);
static_assert(sizeof(msg::VaultUnitInfo) == sizeof(lamem_wire_VaultUnitInfo));
static_assert(offsetof(msg::VaultUnitInfo, unit_id) == offsetof(lamem_wire_VaultUnitInfo, unit_id));
static_assert(offsetof(msg::VaultUnitInfo, first_step) == offsetof(lamem_wire_VaultUnitInfo, first_step));
static_assert(offsetof(msg::VaultUnitInfo, last_step) == offsetof(lamem_wire_VaultUnitInfo, last_step));
static_assert(offsetof(msg::VaultUnitInfo, merged_count) == offsetof(lamem_wire_VaultUnitInfo, merged_count));
static_assert(offsetof(msg::VaultUnitInfo, next_key_cosine) == offsetof(lamem_wire_VaultUnitInfo, next_key_cosine));

// Points a dds sequence at a vector's storage. The serializer only reads it;
// _release = false tells Cyclone it does not own the buffer.
template <class Seq, class T>
void Borrow(const std::vector<T>& v, Seq* s) {
  using Elem = std::remove_pointer_t<decltype(s->_buffer)>;
  static_assert(sizeof(Elem) == sizeof(T));
  if (v.size() > std::numeric_limits<uint32_t>::max())
    throw std::length_error("sequence of " + std::to_string(v.size()) + " elements exceeds the IDL limit of 2^32-1");
  s->_maximum = s->_length = static_cast<uint32_t>(v.size());
  s->_buffer = reinterpret_cast<Elem*>(const_cast<T*>(v.data()));
  s->_release = false;
}

char* Borrow(const std::string& s) { return const_cast<char*>(s.c_str()); }

template <class T, class Seq>
void Copy(const Seq& s, std::vector<T>* v) {
  static_assert(sizeof(*s._buffer) == sizeof(T));
  if (s._length == 0 || s._buffer == nullptr) {
    v->clear();
    return;
  }
  const T* first = reinterpret_cast<const T*>(s._buffer);
  v->assign(first, first + s._length);
}

std::string Copy(const char* s) { return s ? std::string(s) : std::string(); }

void TensorToWire(const Tensor& t, lamem_wire_Tensor* w) {
  w->dtype = static_cast<uint8_t>(t.dtype);
  Borrow(t.shape, &w->shape);
  Borrow(t.data, &w->data);
}

// The dtype code is kept as received: receivers validate it (IsKnownDType)
// together with the shape/size consistency, so a bad sender is reported there.
void TensorFromWire(const lamem_wire_Tensor& w, Tensor* t) {
  t->dtype = static_cast<DType>(w.dtype);
  Copy(w.shape, &t->shape);
  Copy(w.data, &t->data);
}

void TraceToWire(const msg::RetrievalTrace& m, lamem_wire_RetrievalTrace* w) {
  Borrow(m.short_unit_ids, &w->short_unit_ids);
  Borrow(m.short_scores, &w->short_scores);
  Borrow(m.long_unit_ids, &w->long_unit_ids);
  Borrow(m.long_scores, &w->long_scores);
  w->short_vault_size = m.short_vault_size;
  w->long_vault_size = m.long_vault_size;
}

void TraceFromWire(const lamem_wire_RetrievalTrace& w, msg::RetrievalTrace* m) {
  Copy(w.short_unit_ids, &m->short_unit_ids);
  Copy(w.short_scores, &m->short_scores);
  Copy(w.long_unit_ids, &m->long_unit_ids);
  Copy(w.long_scores, &m->long_scores);
  m->short_vault_size = w.short_vault_size;
  m->long_vault_size = w.long_vault_size;
}

// Fixed-size fields of any lamem message, with alignment padding, fit in this.
constexpr size_t kFixedBound = 256;
template <class T>
size_t Seq(const std::vector<T>& v) { return 8 + v.size() * sizeof(T); }  // length + padding + elements
size_t Str(const std::string& s) { return 8 + s.size() + 1; }
size_t TensorBound(const Tensor& t) { return 8 + Seq(t.shape) + Seq(t.data); }

}  // namespace

size_t SerializedSizeBound(const msg::Observation& m) {
  return kFixedBound + Str(m.instruction) + Seq(m.image) + Seq(m.state);
}
size_t SerializedSizeBound(const msg::EncodedObservation& m) {
  return kFixedBound + TensorBound(m.visual_tokens) + TensorBound(m.instruction_tokens) + TensorBound(m.state_tokens);
}
size_t SerializedSizeBound(const msg::MemoryTokens& m) {
  return kFixedBound + TensorBound(m.memory_short) + TensorBound(m.memory_long) + Seq(m.trace.short_unit_ids) +
         Seq(m.trace.short_scores) + Seq(m.trace.long_unit_ids) + Seq(m.trace.long_scores);
}
size_t SerializedSizeBound(const msg::ActionTokens& m) {
  return kFixedBound + TensorBound(m.action_tokens) + TensorBound(m.memory_short) + TensorBound(m.memory_long);
}
size_t SerializedSizeBound(const msg::ActionChunk& m) { return kFixedBound + TensorBound(m.actions); }
size_t SerializedSizeBound(const msg::EpisodeControl& m) { return kFixedBound + Str(m.instruction) + Str(m.task); }
size_t SerializedSizeBound(const msg::ServiceError& m) { return kFixedBound + Str(m.stage) + Str(m.message); }
size_t SerializedSizeBound(const msg::VaultState& m) {
  return kFixedBound + Seq(m.short_units) + Seq(m.long_units);
}
size_t SerializedSizeBound(const msg::Heartbeat& m) {
  return kFixedBound + Str(m.service) + Str(m.version) + Str(m.model_id) + Str(m.vendor);
}

void ToWire(const msg::Observation& m, lamem_wire_Observation* w) {
  w->episode_id = m.episode_id;
  w->step = m.step;
  w->stamp_ns = m.stamp_ns;
  w->seed = m.seed;
  w->instruction = Borrow(m.instruction);
  w->image_format = m.image_format;
  w->width = m.width;
  w->height = m.height;
  Borrow(m.image, &w->image);
  Borrow(m.state, &w->state);
}

void FromWire(const lamem_wire_Observation& w, msg::Observation* m) {
  m->episode_id = w.episode_id;
  m->step = w.step;
  m->stamp_ns = w.stamp_ns;
  m->seed = w.seed;
  m->instruction = Copy(w.instruction);
  m->image_format = w.image_format;
  m->width = w.width;
  m->height = w.height;
  Copy(w.image, &m->image);
  Copy(w.state, &m->state);
}

void ToWire(const msg::EncodedObservation& m, lamem_wire_EncodedObservation* w) {
  w->episode_id = m.episode_id;
  w->step = m.step;
  w->stamp_ns = m.stamp_ns;
  w->seed = m.seed;
  TensorToWire(m.visual_tokens, &w->visual_tokens);
  TensorToWire(m.instruction_tokens, &w->instruction_tokens);
  TensorToWire(m.state_tokens, &w->state_tokens);
}

void FromWire(const lamem_wire_EncodedObservation& w, msg::EncodedObservation* m) {
  m->episode_id = w.episode_id;
  m->step = w.step;
  m->stamp_ns = w.stamp_ns;
  m->seed = w.seed;
  TensorFromWire(w.visual_tokens, &m->visual_tokens);
  TensorFromWire(w.instruction_tokens, &m->instruction_tokens);
  TensorFromWire(w.state_tokens, &m->state_tokens);
}

void ToWire(const msg::MemoryTokens& m, lamem_wire_MemoryTokens* w) {
  w->episode_id = m.episode_id;
  w->step = m.step;
  w->stamp_ns = m.stamp_ns;
  TensorToWire(m.memory_short, &w->memory_short);
  TensorToWire(m.memory_long, &w->memory_long);
  TraceToWire(m.trace, &w->trace);
}

void FromWire(const lamem_wire_MemoryTokens& w, msg::MemoryTokens* m) {
  m->episode_id = w.episode_id;
  m->step = w.step;
  m->stamp_ns = w.stamp_ns;
  TensorFromWire(w.memory_short, &m->memory_short);
  TensorFromWire(w.memory_long, &m->memory_long);
  TraceFromWire(w.trace, &m->trace);
}

void ToWire(const msg::ActionTokens& m, lamem_wire_ActionTokens* w) {
  w->episode_id = m.episode_id;
  w->step = m.step;
  w->stamp_ns = m.stamp_ns;
  w->seed = m.seed;
  TensorToWire(m.action_tokens, &w->action_tokens);
  TensorToWire(m.memory_short, &w->memory_short);
  TensorToWire(m.memory_long, &w->memory_long);
}

void FromWire(const lamem_wire_ActionTokens& w, msg::ActionTokens* m) {
  m->episode_id = w.episode_id;
  m->step = w.step;
  m->stamp_ns = w.stamp_ns;
  m->seed = w.seed;
  TensorFromWire(w.action_tokens, &m->action_tokens);
  TensorFromWire(w.memory_short, &m->memory_short);
  TensorFromWire(w.memory_long, &m->memory_long);
}

void ToWire(const msg::ActionChunk& m, lamem_wire_ActionChunk* w) {
  w->episode_id = m.episode_id;
  w->step = m.step;
  w->stamp_ns = m.stamp_ns;
  TensorToWire(m.actions, &w->actions);
  w->representation = m.representation;
}

void FromWire(const lamem_wire_ActionChunk& w, msg::ActionChunk* m) {
  m->episode_id = w.episode_id;
  m->step = w.step;
  m->stamp_ns = w.stamp_ns;
  TensorFromWire(w.actions, &m->actions);
  // Kept raw, like dtype: an unknown code is the receiver's to reject.
  m->representation = w.representation;
}

void ToWire(const msg::EpisodeControl& m, lamem_wire_EpisodeControl* w) {
  w->episode_id = m.episode_id;
  w->command = m.command;
  w->stamp_ns = m.stamp_ns;
  w->seed = m.seed;
  w->instruction = Borrow(m.instruction);
  w->task = Borrow(m.task);
}

void FromWire(const lamem_wire_EpisodeControl& w, msg::EpisodeControl* m) {
  m->episode_id = w.episode_id;
  m->command = w.command;
  m->stamp_ns = w.stamp_ns;
  m->seed = w.seed;
  m->instruction = Copy(w.instruction);
  m->task = Copy(w.task);
}

void ToWire(const msg::ServiceError& m, lamem_wire_ServiceError* w) {
  w->episode_id = m.episode_id;
  w->step = m.step;
  w->stamp_ns = m.stamp_ns;
  w->stage = Borrow(m.stage);
  w->code = m.code;
  w->message = Borrow(m.message);
}

void FromWire(const lamem_wire_ServiceError& w, msg::ServiceError* m) {
  m->episode_id = w.episode_id;
  m->step = w.step;
  m->stamp_ns = w.stamp_ns;
  m->stage = Copy(w.stage);
  m->code = w.code;
  m->message = Copy(w.message);
}

void ToWire(const msg::VaultState& m, lamem_wire_VaultState* w) {
  w->episode_id = m.episode_id;
  w->last_step = m.last_step;
  w->stamp_ns = m.stamp_ns;
  w->capacity = m.capacity;
  w->short_merges = m.short_merges;
  w->long_merges = m.long_merges;
  Borrow(m.short_units, &w->short_units);
  Borrow(m.long_units, &w->long_units);
  w->open = m.open;
}

void FromWire(const lamem_wire_VaultState& w, msg::VaultState* m) {
  m->episode_id = w.episode_id;
  m->last_step = w.last_step;
  m->stamp_ns = w.stamp_ns;
  m->capacity = w.capacity;
  m->short_merges = w.short_merges;
  m->long_merges = w.long_merges;
  Copy(w.short_units, &m->short_units);
  Copy(w.long_units, &m->long_units);
  m->open = w.open;
}

void ToWire(const msg::Heartbeat& m, lamem_wire_Heartbeat* w) {
  w->instance_id = m.instance_id;
  w->stamp_ns = m.stamp_ns;
  w->service = Borrow(m.service);
  w->version = Borrow(m.version);
  w->model_id = Borrow(m.model_id);
  w->vendor = Borrow(m.vendor);
  w->ready = m.ready;
  w->load = m.load;
  w->handled = m.handled;
  w->errors = m.errors;
}

void FromWire(const lamem_wire_Heartbeat& w, msg::Heartbeat* m) {
  m->instance_id = w.instance_id;
  m->stamp_ns = w.stamp_ns;
  m->service = Copy(w.service);
  m->version = Copy(w.version);
  m->model_id = Copy(w.model_id);
  m->vendor = Copy(w.vendor);
  m->ready = w.ready;
  m->load = w.load;
  m->handled = w.handled;
  m->errors = w.errors;
}

}  // namespace lamem::transport::cyclone

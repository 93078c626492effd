// The fields of every wire message, in idl/lamem.idl order: one X(name) per
// field. operator== (messages.cc), both vendors' converters and Cyclone's size
// bound are expanded from these lists, so a new field is its IDL line, its
// member in messages.h, its name here and its check in validate.cc; no
// converter changes. message_fields_test checks every list against the IDL.
// Macros only; no state.
#pragma once

#define LAMEM_FIELDS_Observation(X) \
  X(episode_id) X(step) X(stamp_ns) X(seed) X(instruction) X(image_format) X(width) X(height) X(image) X(state)
#define LAMEM_FIELDS_EncodedObservation(X) \
  X(episode_id) X(step) X(stamp_ns) X(seed) X(visual_tokens) X(instruction_tokens) X(state_tokens)
#define LAMEM_FIELDS_RetrievalTrace(X) \
  X(short_unit_ids) X(short_scores) X(long_unit_ids) X(long_scores) X(short_vault_size) X(long_vault_size)
#define LAMEM_FIELDS_MemoryTokens(X) X(episode_id) X(step) X(stamp_ns) X(memory_short) X(memory_long) X(trace)
#define LAMEM_FIELDS_ActionTokens(X) \
  X(episode_id) X(step) X(stamp_ns) X(seed) X(action_tokens) X(memory_short) X(memory_long)
#define LAMEM_FIELDS_ActionChunk(X) X(episode_id) X(step) X(stamp_ns) X(actions) X(representation)
#define LAMEM_FIELDS_EpisodeControl(X) X(episode_id) X(command) X(stamp_ns) X(seed) X(instruction) X(task)
#define LAMEM_FIELDS_ServiceError(X) X(episode_id) X(step) X(stamp_ns) X(stage) X(code) X(message)
#define LAMEM_FIELDS_VaultUnitInfo(X) X(unit_id) X(first_step) X(last_step) X(merged_count) X(next_key_cosine)
#define LAMEM_FIELDS_VaultState(X) \
  X(episode_id) X(last_step) X(stamp_ns) X(capacity) X(short_merges) X(long_merges) X(short_units) X(long_units) X(open)
#define LAMEM_FIELDS_Heartbeat(X) \
  X(instance_id) X(stamp_ns) X(service) X(version) X(model_id) X(vendor) X(ready) X(load) X(handled) X(errors)
#define LAMEM_FIELDS_MemorySync(X) \
  X(episode_id) X(stamp_ns) X(requester) X(shard) X(num_shards) X(replica) X(last_step) X(found) X(snapshot)

// The messages that travel on a topic of their own, and with the structs they
// nest (RetrievalTrace, VaultUnitInfo) every message of the IDL.
#define LAMEM_TOPIC_MESSAGES(M)                                                                               \
  M(Observation) M(EncodedObservation) M(MemoryTokens) M(ActionTokens) M(ActionChunk) M(EpisodeControl) \
      M(ServiceError) M(VaultState) M(Heartbeat) M(MemorySync)
#define LAMEM_WIRE_MESSAGES(M) M(RetrievalTrace) M(VaultUnitInfo) LAMEM_TOPIC_MESSAGES(M)

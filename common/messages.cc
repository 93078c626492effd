#include "common/messages.h"

#include <tuple>

namespace lamem::msg {

bool IsKnownActionRepresentation(uint8_t code) {
  return code == static_cast<uint8_t>(ActionRepresentation::kDelta) ||
         code == static_cast<uint8_t>(ActionRepresentation::kAbsolute);
}

// std::tie keeps each comparison a one-liner that lists every field; a field
// added to a struct but not here is the bug to look for in review.
bool operator==(const RetrievalTrace& a, const RetrievalTrace& b) {
  return std::tie(a.short_unit_ids, a.short_scores, a.long_unit_ids, a.long_scores, a.short_vault_size,
                  a.long_vault_size) == std::tie(b.short_unit_ids, b.short_scores, b.long_unit_ids,
                                                 b.long_scores, b.short_vault_size, b.long_vault_size);
}
bool operator==(const VaultUnitInfo& a, const VaultUnitInfo& b) {
  return std::tie(a.unit_id, a.first_step, a.last_step, a.merged_count, a.next_key_cosine) ==
         std::tie(b.unit_id, b.first_step, b.last_step, b.merged_count, b.next_key_cosine);
}
bool operator==(const Observation& a, const Observation& b) {
  return std::tie(a.episode_id, a.step, a.stamp_ns, a.seed, a.instruction, a.image_format, a.width, a.height,
                  a.image, a.state) == std::tie(b.episode_id, b.step, b.stamp_ns, b.seed, b.instruction,
                                                b.image_format, b.width, b.height, b.image, b.state);
}
bool operator==(const EncodedObservation& a, const EncodedObservation& b) {
  return std::tie(a.episode_id, a.step, a.stamp_ns, a.seed, a.visual_tokens, a.instruction_tokens, a.state_tokens) ==
         std::tie(b.episode_id, b.step, b.stamp_ns, b.seed, b.visual_tokens, b.instruction_tokens, b.state_tokens);
}
bool operator==(const MemoryTokens& a, const MemoryTokens& b) {
  return std::tie(a.episode_id, a.step, a.stamp_ns, a.memory_short, a.memory_long, a.trace) ==
         std::tie(b.episode_id, b.step, b.stamp_ns, b.memory_short, b.memory_long, b.trace);
}
bool operator==(const ActionTokens& a, const ActionTokens& b) {
  return std::tie(a.episode_id, a.step, a.stamp_ns, a.seed, a.action_tokens, a.memory_short, a.memory_long) ==
         std::tie(b.episode_id, b.step, b.stamp_ns, b.seed, b.action_tokens, b.memory_short, b.memory_long);
}
bool operator==(const ActionChunk& a, const ActionChunk& b) {
  return std::tie(a.episode_id, a.step, a.stamp_ns, a.actions, a.representation) ==
         std::tie(b.episode_id, b.step, b.stamp_ns, b.actions, b.representation);
}
bool operator==(const EpisodeControl& a, const EpisodeControl& b) {
  return std::tie(a.episode_id, a.command, a.stamp_ns, a.seed, a.instruction, a.task) ==
         std::tie(b.episode_id, b.command, b.stamp_ns, b.seed, b.instruction, b.task);
}
bool operator==(const ServiceError& a, const ServiceError& b) {
  return std::tie(a.episode_id, a.step, a.stamp_ns, a.stage, a.code, a.message) ==
         std::tie(b.episode_id, b.step, b.stamp_ns, b.stage, b.code, b.message);
}
bool operator==(const VaultState& a, const VaultState& b) {
  return std::tie(a.episode_id, a.last_step, a.stamp_ns, a.capacity, a.short_merges, a.long_merges,
                  a.short_units, a.long_units, a.open) ==
         std::tie(b.episode_id, b.last_step, b.stamp_ns, b.capacity, b.short_merges, b.long_merges,
                  b.short_units, b.long_units, b.open);
}
bool operator==(const Heartbeat& a, const Heartbeat& b) {
  return std::tie(a.instance_id, a.stamp_ns, a.service, a.version, a.model_id, a.vendor, a.ready, a.load,
                  a.handled, a.errors) == std::tie(b.instance_id, b.stamp_ns, b.service, b.version, b.model_id,
                                                   b.vendor, b.ready, b.load, b.handled, b.errors);
}

}  // namespace lamem::msg

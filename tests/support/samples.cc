#include "tests/support/samples.h"

#include <algorithm>
#include <string>

namespace lamem::testing {
namespace {

uint64_t Mix(uint64_t x) {  // splitmix64 finaliser
  x += 0x9e3779b97f4a7c15ull;
  x = (x ^ (x >> 30)) * 0xbf58476d1ce4e5b9ull;
  x = (x ^ (x >> 27)) * 0x94d049bb133111ebull;
  return x ^ (x >> 31);
}

std::vector<uint8_t> Bytes(uint64_t seed, size_t n) {
  std::vector<uint8_t> b(n);
  uint64_t s = seed;
  for (size_t i = 0; i < n; i += 8) {
    s = Mix(s);
    for (size_t k = 0; k < 8 && i + k < n; ++k) b[i + k] = static_cast<uint8_t>(s >> (8 * k));
  }
  return b;
}

// A tensor whose payload is about `bytes` bytes: [bytes/4/16 x 16] float32.
Tensor SizedTensor(uint64_t seed, size_t bytes) {
  uint32_t rows = static_cast<uint32_t>(bytes / (4 * 16));
  return MakeTensor(seed, rows, 16);
}

}  // namespace

Tensor MakeTensor(uint64_t seed, uint32_t rows, uint32_t cols) {
  Tensor t = Tensor::Zeros(DType::kF32, {rows, cols});
  uint64_t s = seed;
  for (size_t i = 0; i < t.NumElements(); ++i) {
    s = Mix(s);
    t.f32()[i] = static_cast<float>(static_cast<int64_t>(s >> 40) - (1 << 23)) / (1 << 20);
  }
  return t;
}

template <>
msg::Observation MakeSample(uint64_t seed, size_t n) {
  msg::Observation o;
  o.episode_id = static_cast<int64_t>(seed % 1000) + 1;
  o.step = static_cast<int32_t>(seed % 97);
  o.stamp_ns = static_cast<int64_t>(Mix(seed) >> 2);
  o.seed = static_cast<int64_t>(Mix(seed + 1) >> 1);
  o.instruction = "put the red block in the bowl #" + std::to_string(seed);
  o.image_format = 0;
  o.width = static_cast<uint32_t>(std::max<size_t>(1, n / 3));
  o.height = 1;
  o.image = Bytes(seed, o.width * 3);
  // A tabletop-like proprioceptive vector; its length varies with the seed (0 included).
  for (uint64_t i = 0; i < seed % 5; ++i) o.state.push_back(0.01f * static_cast<float>(seed % 37) - 0.125f * static_cast<float>(i));
  return o;
}

template <>
msg::EncodedObservation MakeSample(uint64_t seed, size_t n) {
  msg::EncodedObservation e;
  e.episode_id = static_cast<int64_t>(seed % 1000) + 1;
  e.step = static_cast<int32_t>(seed % 89);
  e.stamp_ns = static_cast<int64_t>(Mix(seed) >> 3);
  e.seed = -static_cast<int64_t>(seed);
  e.visual_tokens = SizedTensor(seed, n);
  e.instruction_tokens = MakeTensor(seed + 7, 3, 5).ToDType(DType::kBF16);
  e.state_tokens = MakeTensor(seed + 11, static_cast<uint32_t>(seed % 2), 5);  // s_t [1 x C], or [0 x C]
  return e;
}

template <>
msg::MemoryTokens MakeSample(uint64_t seed, size_t n) {
  msg::MemoryTokens m;
  m.episode_id = static_cast<int64_t>(seed % 1000) + 1;
  m.step = static_cast<int32_t>(seed % 83);
  m.stamp_ns = static_cast<int64_t>(Mix(seed) >> 4);
  m.memory_short = SizedTensor(seed, n);
  m.memory_long = MakeTensor(seed + 3, 4, 8).ToDType(DType::kF16);
  m.trace.short_unit_ids = {1, 4, static_cast<int32_t>(seed % 50)};
  m.trace.short_scores = {0.5f, -0.25f, 0.125f};
  m.trace.long_unit_ids = {2};
  m.trace.long_scores = {0.75f};
  m.trace.short_vault_size = 16;
  m.trace.long_vault_size = static_cast<uint32_t>(seed % 16);
  return m;
}

template <>
msg::ActionTokens MakeSample(uint64_t seed, size_t n) {
  msg::ActionTokens a;
  a.episode_id = static_cast<int64_t>(seed % 1000) + 1;
  a.step = static_cast<int32_t>(seed % 79);
  a.stamp_ns = static_cast<int64_t>(Mix(seed) >> 5);
  a.seed = static_cast<int64_t>(Mix(seed));
  a.action_tokens = SizedTensor(seed, n);
  a.memory_short = MakeTensor(seed + 5, 6, 8);  // policy-side conditioning (Table-4 ablations)
  a.memory_long = MakeTensor(seed + 6, 0, 8);   // an empty vault: [0 x C]
  return a;
}

template <>
msg::ActionChunk MakeSample(uint64_t seed, size_t n) {
  msg::ActionChunk c;
  c.episode_id = static_cast<int64_t>(seed % 1000) + 1;
  c.step = static_cast<int32_t>(seed % 73);
  c.stamp_ns = static_cast<int64_t>(Mix(seed) >> 6);
  c.actions = n == 0 ? Tensor::Zeros(DType::kF32, {0, 7}) : MakeTensor(seed, static_cast<uint32_t>(std::max<size_t>(1, n / 28)), 7);
  c.representation = static_cast<uint8_t>(seed % 2);  // delta or absolute
  return c;
}

template <>
msg::EpisodeControl MakeSample(uint64_t seed, size_t n) {
  msg::EpisodeControl c;
  c.episode_id = static_cast<int64_t>(seed % 1000) + 1;
  c.command = static_cast<uint8_t>(seed % 3);
  c.stamp_ns = static_cast<int64_t>(Mix(seed) >> 7);
  c.seed = static_cast<int64_t>(seed * 31);
  c.instruction = std::string(n, 'i') + " open the drawer";
  c.task = "restore";
  return c;
}

template <>
msg::ServiceError MakeSample(uint64_t seed, size_t n) {
  msg::ServiceError e;
  e.episode_id = static_cast<int64_t>(seed % 1000) + 1;
  e.step = static_cast<int32_t>(seed % 71);
  e.stamp_ns = static_cast<int64_t>(Mix(seed) >> 8);
  e.stage = "memory";
  e.code = static_cast<int32_t>(seed % 11);
  e.message = "visual_tokens.shape[1]: expected 256, got 255 " + std::string(n, 'x');
  return e;
}

template <>
msg::VaultState MakeSample(uint64_t seed, size_t n) {
  msg::VaultState v;
  v.episode_id = static_cast<int64_t>(seed % 1000) + 1;
  v.last_step = static_cast<int32_t>(seed % 67);
  v.stamp_ns = static_cast<int64_t>(Mix(seed) >> 9);
  v.capacity = 16;
  v.short_merges = 3;
  v.long_merges = static_cast<uint32_t>(seed % 5);
  size_t units = std::max<size_t>(1, n / 20);
  for (size_t i = 0; i < units; ++i) {
    msg::VaultUnitInfo u;
    u.unit_id = static_cast<int32_t>(i);
    u.first_step = static_cast<int32_t>(2 * i);
    u.last_step = static_cast<int32_t>(2 * i + 1);
    u.merged_count = 2;
    u.next_key_cosine = 0.5f / static_cast<float>(i + 1);
    v.short_units.push_back(u);
    if (i % 2 == 0) v.long_units.push_back(u);
  }
  v.open = seed % 2 == 0;
  return v;
}

template <>
msg::Heartbeat MakeSample(uint64_t seed, size_t n) {
  msg::Heartbeat h;
  h.instance_id = static_cast<int64_t>(Mix(seed) >> 1);
  h.stamp_ns = static_cast<int64_t>(Mix(seed) >> 10);
  h.service = "encoder";
  h.version = "0.1.0";
  h.model_id = "tiny-untrained" + std::string(n, '+');
  h.vendor = "cyclone";
  h.ready = true;
  h.load = 0.25f;
  h.handled = seed * 3;
  h.errors = seed % 2;
  return h;
}

template <>
msg::MemorySync MakeSample(uint64_t seed, size_t n) {
  msg::MemorySync m;
  m.episode_id = static_cast<int64_t>(seed % 1000) + 1;
  m.stamp_ns = static_cast<int64_t>(Mix(seed) >> 11);
  m.requester = static_cast<int64_t>(Mix(seed + 1) >> 1);
  m.shard = static_cast<int32_t>(seed % 3);
  m.num_shards = 3;
  m.replica = static_cast<int32_t>(seed % 2);
  m.last_step = static_cast<int32_t>(seed % 59);
  m.found = seed % 2 == 1;
  m.snapshot.resize(n);
  for (size_t i = 0; i < n; ++i) m.snapshot[i] = static_cast<uint8_t>(Mix(seed + i) >> 56);
  return m;
}

}  // namespace lamem::testing

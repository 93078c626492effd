#include "common/model/config.h"

#include <cmath>
#include <fstream>
#include <limits>
#include <stdexcept>
#include <type_traits>
#include <sstream>

#include <nlohmann/json.hpp>

#include "common/model/memory_consumption.h"
#include "common/nn/transformer_block.h"

namespace lamem {
namespace {

using nlohmann::json;
using nn::Status;
using nn::InvalidArgumentError;
using nn::NotFoundError;

// Reads j[key] into *v; a missing key keeps the default only when optional.
template <class T>
Status Get(const json& j, const char* section, const char* key, T* v, bool optional = false) {
  if (!j.contains(key)) {
    if (optional) return Status::Ok();
    return InvalidArgumentError(std::string("config: missing ") + section + "." + key);
  }
  try {
    if constexpr (std::is_same_v<T, int>) {
      // Read wide first: get<int> would silently truncate 1e11 to some int.
      const auto& x = j.at(key);
      if (!x.is_number_integer()) throw std::invalid_argument("not an integer: " + x.dump());
      const long long w = x.get<long long>();
      if (w < std::numeric_limits<int>::min() || w > std::numeric_limits<int>::max())
        throw std::out_of_range("out of range: " + x.dump());
      *v = static_cast<int>(w);
    } else {
      *v = j.at(key).get<T>();
    }
  } catch (const std::exception& e) {
    return InvalidArgumentError(std::string("config: bad ") + section + "." + key + ": " + e.what());
  }
  return Status::Ok();
}

// Upper bound of every size: far above the paper model (C = 4096, ffn 11008,
// vocab 32000), low enough that no product of two sizes overflows an int.
constexpr long long kMaxDim = 1 << 17;

Status Positive(const char* field, long long v) {
  if (v <= 0) return InvalidArgumentError(std::string("config: ") + field + " must be > 0, got " + std::to_string(v));
  if (v > kMaxDim)
    return InvalidArgumentError(std::string("config: ") + field + " = " + std::to_string(v) + " exceeds " +
                                std::to_string(kMaxDim));
  return Status::Ok();
}

constexpr struct {
  MemoryConsumer value;
  const char* name;
} kConsumers[] = {{MemoryConsumer::kWeaver, "weaver"},
                  {MemoryConsumer::kPolicySide, "policy_side"},
                  {MemoryConsumer::kRawRetrieval, "raw_retrieval"},
                  {MemoryConsumer::kWeaverRaw, "weaver_raw"}};

Status ParseConsumer(const json& m, MemoryConsumer* out) {
  std::string name = "weaver";
  LAMEM_RETURN_IF_ERROR(Get(m, "memory", "consumer", &name, true));
  for (const auto& c : kConsumers)
    if (name == c.name) {
      *out = c.value;
      return Status::Ok();
    }
  return InvalidArgumentError("config: memory.consumer must be \"weaver\", \"policy_side\", \"raw_retrieval\" or "
                              "\"weaver_raw\", got \"" +
                              name + "\"");
}

constexpr struct {
  ActionRepresentation value;
  const char* name;
} kRepresentations[] = {{ActionRepresentation::kDelta, "delta"}, {ActionRepresentation::kAbsolute, "absolute"}};

// "state" (optional; absent or empty: S = 0). Sizes and names are checked by
// ValidateConfig.
Status ParseState(const json& j, StateConfig* out) {
  if (!j.contains("state")) return Status::Ok();
  const json& s = j["state"];
  if (!s.is_object()) return InvalidArgumentError("config: state must be an object {names, units}");
  LAMEM_RETURN_IF_ERROR(Get(s, "state", "names", &out->names, true));
  LAMEM_RETURN_IF_ERROR(Get(s, "state", "units", &out->units, true));
  return Status::Ok();
}

// "action_space" (optional; absent: the delta defaults). When present it
// must be complete: a checkpoint that names its action space names all of it.
Status ParseActionSpace(const json& j, ActionSpaceConfig* out) {
  if (!j.contains("action_space")) return Status::Ok();
  const json& a = j["action_space"];
  if (!a.is_object()) return InvalidArgumentError("config: action_space must be an object {representation, names, units}");
  std::string rep;
  LAMEM_RETURN_IF_ERROR(Get(a, "action_space", "representation", &rep));
  bool known = false;
  for (const auto& r : kRepresentations)
    if (rep == r.name) {
      out->representation = r.value;
      known = true;
    }
  if (!known)
    return InvalidArgumentError("config: action_space.representation must be \"delta\" or \"absolute\", got \"" +
                                rep + "\"");
  LAMEM_RETURN_IF_ERROR(Get(a, "action_space", "names", &out->names));
  LAMEM_RETURN_IF_ERROR(Get(a, "action_space", "units", &out->units));
  return Status::Ok();
}

// names.size() == units.size(), names non-empty and unique.
Status CheckNames(const std::string& section, const std::vector<std::string>& names,
                  const std::vector<std::string>& units) {
  if (names.size() != units.size())
    return InvalidArgumentError("config: " + section + ".names has " + std::to_string(names.size()) + " entries, " +
                                section + ".units " + std::to_string(units.size()));
  for (size_t i = 0; i < names.size(); ++i) {
    if (names[i].empty()) return InvalidArgumentError("config: " + section + ".names[" + std::to_string(i) + "] is empty");
    for (size_t k = 0; k < i; ++k)
      if (names[k] == names[i])
        return InvalidArgumentError("config: " + section + ".names[" + std::to_string(i) + "] \"" + names[i] +
                                    "\" repeats names[" + std::to_string(k) + "]");
  }
  return Status::Ok();
}

}  // namespace

const char* ActionRepresentationName(ActionRepresentation r) {
  for (const auto& k : kRepresentations)
    if (k.value == r) return k.name;
  return "unknown";
}

bool ActionSpaceConfig::IsDefault() const {
  const ActionSpaceConfig d;
  return representation == d.representation && names == d.names && units == d.units;
}

const char* MemoryConsumerName(MemoryConsumer c) {
  for (const auto& k : kConsumers)
    if (k.value == c) return k.name;
  return "unknown";
}

int ModelConfig::VisionFeatureDim() const {
  int f = 0;
  for (const auto& v : vision) f += v.width;
  return f;
}

// The memory-consumer questions are MemoryConsumption's (memory_consumption.h);
// these are shorthands for one-off callers. The serving path creates its
// MemoryConsumption once.
bool ModelConfig::WeavesMemory() const { return MemoryConsumption::Create(*this)->Weaves(); }
bool ModelConfig::RawMemory() const { return !MemoryConsumption::Create(*this)->Condenses(); }
int ModelConfig::NumMemoryTokens() const { return MemoryConsumption::Create(*this)->NumWovenTokens(); }
bool ModelConfig::MemoryToActionExpert() const { return MemoryConsumption::Create(*this)->ToActionExpert(); }
ConditioningRows ModelConfig::MemoryShortRows() const { return MemoryConsumption::Create(*this)->ReadRows(false); }
ConditioningRows ModelConfig::MemoryLongRows() const { return MemoryConsumption::Create(*this)->ReadRows(true); }
ConditioningRows ModelConfig::PolicyMemoryShortRows() const {
  return MemoryConsumption::Create(*this)->PolicyRows(false);
}
ConditioningRows ModelConfig::PolicyMemoryLongRows() const {
  return MemoryConsumption::Create(*this)->PolicyRows(true);
}

int ModelConfig::SequenceLength(int n_prompt) const {
  return n_prompt + NumMemoryTokens() + NumPatches() + NumStateTokens() + llm.n_action_queries;
}

Status ParseConfig(const std::string& text, ModelConfig* out) {
  json j = json::parse(text, nullptr, /*allow_exceptions=*/false);
  if (j.is_discarded() || !j.is_object()) return InvalidArgumentError("config: not a JSON object");
  ModelConfig c;
  LAMEM_RETURN_IF_ERROR(Get(j, "", "name", &c.name));
  LAMEM_RETURN_IF_ERROR(Get(j, "", "note", &c.note, true));
  LAMEM_RETURN_IF_ERROR(Get(j, "", "image_size", &c.image_size));
  if (!j.contains("vision") || !j["vision"].is_array())
    return InvalidArgumentError("config: missing vision (an array of backbones)");
  for (const auto& v : j["vision"]) {
    VisionConfig vc;
    LAMEM_RETURN_IF_ERROR(Get(v, "vision", "patch", &vc.patch));
    LAMEM_RETURN_IF_ERROR(Get(v, "vision", "width", &vc.width));
    LAMEM_RETURN_IF_ERROR(Get(v, "vision", "depth", &vc.depth));
    LAMEM_RETURN_IF_ERROR(Get(v, "vision", "heads", &vc.heads));
    LAMEM_RETURN_IF_ERROR(Get(v, "vision", "mlp", &vc.mlp));
    LAMEM_RETURN_IF_ERROR(Get(v, "vision", "class_token", &vc.class_token));
    LAMEM_RETURN_IF_ERROR(Get(v, "vision", "registers", &vc.registers));
    LAMEM_RETURN_IF_ERROR(Get(v, "vision", "layerscale", &vc.layerscale));
    LAMEM_RETURN_IF_ERROR(Get(v, "vision", "mean", &vc.mean));
    LAMEM_RETURN_IF_ERROR(Get(v, "vision", "std", &vc.std));
    c.vision.push_back(vc);
  }
  if (!j.contains("llm") || !j.contains("memory") || !j.contains("action_expert"))
    return InvalidArgumentError("config: needs llm, memory and action_expert sections");
  const json& l = j["llm"];
  LAMEM_RETURN_IF_ERROR(Get(l, "llm", "vocab", &c.llm.vocab));
  LAMEM_RETURN_IF_ERROR(Get(l, "llm", "hidden", &c.llm.hidden));
  LAMEM_RETURN_IF_ERROR(Get(l, "llm", "layers", &c.llm.layers));
  LAMEM_RETURN_IF_ERROR(Get(l, "llm", "heads", &c.llm.heads));
  LAMEM_RETURN_IF_ERROR(Get(l, "llm", "ffn", &c.llm.ffn));
  LAMEM_RETURN_IF_ERROR(Get(l, "llm", "rope_theta", &c.llm.rope_theta));
  LAMEM_RETURN_IF_ERROR(Get(l, "llm", "rms_eps", &c.llm.rms_eps));
  LAMEM_RETURN_IF_ERROR(Get(l, "llm", "n_action_queries", &c.llm.n_action_queries));
  LAMEM_RETURN_IF_ERROR(Get(l, "llm", "max_instruction_tokens", &c.llm.max_instruction_tokens));
  const json& m = j["memory"];
  LAMEM_RETURN_IF_ERROR(Get(m, "memory", "n_short_tokens", &c.memory.n_short_tokens));
  LAMEM_RETURN_IF_ERROR(Get(m, "memory", "capacity", &c.memory.capacity));
  LAMEM_RETURN_IF_ERROR(Get(m, "memory", "top_k", &c.memory.top_k));
  LAMEM_RETURN_IF_ERROR(Get(m, "memory", "n_query_slots", &c.memory.n_query_slots));
  LAMEM_RETURN_IF_ERROR(Get(m, "memory", "n_short_latents", &c.memory.n_short_latents));
  LAMEM_RETURN_IF_ERROR(Get(m, "memory", "n_long_latents", &c.memory.n_long_latents));
  LAMEM_RETURN_IF_ERROR(Get(m, "memory", "heads", &c.memory.heads));
  LAMEM_RETURN_IF_ERROR(Get(m, "memory", "mlp_ratio", &c.memory.mlp_ratio));
  LAMEM_RETURN_IF_ERROR(Get(m, "memory", "blocks", &c.memory.blocks));
  LAMEM_RETURN_IF_ERROR(Get(m, "memory", "use_short", &c.memory.use_short));
  LAMEM_RETURN_IF_ERROR(Get(m, "memory", "use_long", &c.memory.use_long));
  LAMEM_RETURN_IF_ERROR(ParseConsumer(m, &c.memory.consumer));
  LAMEM_RETURN_IF_ERROR(Get(m, "memory", "time_code", &c.memory.time_code, true));
  LAMEM_RETURN_IF_ERROR(Get(m, "memory", "curator_residual", &c.memory.curator_residual, true));
  std::string gate = "none";
  LAMEM_RETURN_IF_ERROR(Get(m, "memory", "gate", &gate, true));
  if (gate != "none" && gate != "tanh")
    return InvalidArgumentError("config: memory.gate must be \"none\" or \"tanh\", got \"" + gate + "\"");
  c.memory.gated = gate == "tanh";
  const json& a = j["action_expert"];
  LAMEM_RETURN_IF_ERROR(Get(a, "action_expert", "hidden", &c.action_expert.hidden));
  LAMEM_RETURN_IF_ERROR(Get(a, "action_expert", "depth", &c.action_expert.depth));
  LAMEM_RETURN_IF_ERROR(Get(a, "action_expert", "heads", &c.action_expert.heads));
  LAMEM_RETURN_IF_ERROR(Get(a, "action_expert", "horizon", &c.action_expert.horizon));
  LAMEM_RETURN_IF_ERROR(Get(a, "action_expert", "action_dim", &c.action_expert.action_dim));
  LAMEM_RETURN_IF_ERROR(Get(a, "action_expert", "train_steps", &c.action_expert.train_steps));
  LAMEM_RETURN_IF_ERROR(Get(a, "action_expert", "inference_steps", &c.action_expert.inference_steps));
  LAMEM_RETURN_IF_ERROR(Get(a, "action_expert", "cfg_scale", &c.action_expert.cfg_scale));
  LAMEM_RETURN_IF_ERROR(ParseState(j, &c.state));
  LAMEM_RETURN_IF_ERROR(ParseActionSpace(j, &c.action_space));
  LAMEM_RETURN_IF_ERROR(ValidateConfig(c));
  *out = std::move(c);
  return Status::Ok();
}

Status LoadConfig(const std::string& path, ModelConfig* out) {
  std::ifstream f(path);
  if (!f) return NotFoundError("cannot read config " + path);
  std::stringstream ss;
  ss << f.rdbuf();
  return nn::WithContext(ParseConfig(ss.str(), out), path);
}

Status ValidateConfig(const ModelConfig& c) {
  LAMEM_RETURN_IF_ERROR(Positive("image_size", c.image_size));
  if (c.image_size > 4096) return InvalidArgumentError("config: image_size must be <= 4096");
  if (c.vision.empty()) return InvalidArgumentError("config: vision needs at least one backbone");
  for (size_t i = 0; i < c.vision.size(); ++i) {
    const auto& v = c.vision[i];
    const std::string f = "vision[" + std::to_string(i) + "]";
    LAMEM_RETURN_IF_ERROR(Positive((f + ".patch").c_str(), v.patch));
    LAMEM_RETURN_IF_ERROR(Positive((f + ".width").c_str(), v.width));
    LAMEM_RETURN_IF_ERROR(Positive((f + ".heads").c_str(), v.heads));
    LAMEM_RETURN_IF_ERROR(Positive((f + ".mlp").c_str(), v.mlp));
    if (v.depth < 2) return InvalidArgumentError("config: " + f + ".depth must be >= 2 (features come from the second-to-last block)");
    if (v.width % v.heads) return InvalidArgumentError("config: " + f + ".width not divisible by heads");
    if (v.registers < 0) return InvalidArgumentError("config: " + f + ".registers < 0");
    if (c.image_size % v.patch) return InvalidArgumentError("config: image_size not a multiple of " + f + ".patch");
    if (c.image_size / v.patch != c.image_size / c.vision[0].patch)
      return InvalidArgumentError("config: backbones must share one patch grid (" + f + ")");
    for (float s : v.std)
      if (!(s > 0)) return InvalidArgumentError("config: " + f + ".std must be > 0");
  }
  const auto& l = c.llm;
  LAMEM_RETURN_IF_ERROR(Positive("llm.vocab", l.vocab));
  LAMEM_RETURN_IF_ERROR(Positive("llm.hidden", l.hidden));
  LAMEM_RETURN_IF_ERROR(Positive("llm.layers", l.layers));
  LAMEM_RETURN_IF_ERROR(Positive("llm.heads", l.heads));
  LAMEM_RETURN_IF_ERROR(Positive("llm.ffn", l.ffn));
  LAMEM_RETURN_IF_ERROR(Positive("llm.n_action_queries", l.n_action_queries));
  LAMEM_RETURN_IF_ERROR(Positive("llm.max_instruction_tokens", l.max_instruction_tokens));
  if (l.hidden % l.heads || (l.hidden / l.heads) % 2)
    return InvalidArgumentError("config: llm.hidden/heads must be an even integer (RoPE)");
  if (!(l.rope_theta > 0) || !(l.rms_eps > 0)) return InvalidArgumentError("config: llm.rope_theta and rms_eps must be > 0");
  const auto& m = c.memory;
  for (long long v : {m.n_short_tokens, m.capacity, m.top_k, m.n_query_slots, m.n_short_latents, m.n_long_latents,
                      m.heads, m.blocks})
    if (v > kMaxDim) return InvalidArgumentError("config: memory sizes must be <= " + std::to_string(kMaxDim));
  if (!(m.mlp_ratio <= 64)) return InvalidArgumentError("config: memory.mlp_ratio must be <= 64");
  if (m.n_short_tokens < 0 || m.capacity < 0 || m.top_k < 0 || m.n_query_slots < 0 || m.n_short_latents < 0 ||
      m.n_long_latents < 0 || m.heads < 0 || m.blocks < 0 || !(m.mlp_ratio >= 0))
    return InvalidArgumentError("config: memory sizes must be >= 0");
  if ((m.use_short || m.use_long) && (m.heads <= 0 || l.hidden % m.heads))
    return InvalidArgumentError("config: memory.heads must divide llm.hidden");
  if (m.gated && m.consumer != MemoryConsumer::kWeaver && m.consumer != MemoryConsumer::kWeaverRaw)
    return InvalidArgumentError(std::string("config: memory.gate \"tanh\" gates the woven memory, but memory.consumer ") +
                                MemoryConsumerName(m.consumer) + " weaves none");
  if (!(m.time_code >= 0) || !std::isfinite(m.time_code))
    return InvalidArgumentError("config: memory.time_code must be a finite number >= 0, got " +
                                std::to_string(m.time_code));
  const auto& a = c.action_expert;
  LAMEM_RETURN_IF_ERROR(Positive("action_expert.hidden", a.hidden));
  LAMEM_RETURN_IF_ERROR(Positive("action_expert.depth", a.depth));
  LAMEM_RETURN_IF_ERROR(Positive("action_expert.heads", a.heads));
  LAMEM_RETURN_IF_ERROR(Positive("action_expert.horizon", a.horizon));
  LAMEM_RETURN_IF_ERROR(Positive("action_expert.action_dim", a.action_dim));
  LAMEM_RETURN_IF_ERROR(Positive("action_expert.train_steps", a.train_steps));
  LAMEM_RETURN_IF_ERROR(Positive("action_expert.inference_steps", a.inference_steps));
  if (a.hidden % a.heads) return InvalidArgumentError("config: action_expert.hidden not divisible by heads");
  if (a.train_steps % a.inference_steps)
    return InvalidArgumentError("config: action_expert.train_steps must be a multiple of inference_steps");
  if (!(a.cfg_scale >= 0)) return InvalidArgumentError("config: action_expert.cfg_scale must be >= 0");
  LAMEM_RETURN_IF_ERROR(CheckNames("state", c.state.names, c.state.units));
  if (c.state.dim() > StateConfig::kMaxStateDim)
    return InvalidArgumentError("config: state.names has " + std::to_string(c.state.dim()) + " entries, at most " +
                                std::to_string(StateConfig::kMaxStateDim));
  const auto& as = c.action_space;
  LAMEM_RETURN_IF_ERROR(CheckNames("action_space", as.names, as.units));
  if (static_cast<int>(as.names.size()) != a.action_dim)
    return InvalidArgumentError("config: action_space.names has " + std::to_string(as.names.size()) +
                                " entries" + (as.IsDefault() ? " (the delta default: action_space is absent)" : "") +
                                ", action_expert.action_dim is " + std::to_string(a.action_dim));
  // The robot converts an absolute row [x, y, z, roll, pitch, yaw, gripper]
  // itself (services/robot/robot_client.h); no other layout is defined.
  if (as.representation == ActionRepresentation::kAbsolute && a.action_dim != 7)
    return InvalidArgumentError("config: action_space.representation \"absolute\" needs action_expert.action_dim 7, got " +
                                std::to_string(a.action_dim));
  return Status::Ok();
}

std::string ConfigToJson(const ModelConfig& c) {
  json j;
  j["name"] = c.name;
  if (!c.note.empty()) j["note"] = c.note;
  j["image_size"] = c.image_size;
  j["vision"] = json::array();
  for (const auto& v : c.vision)
    j["vision"].push_back({{"patch", v.patch}, {"width", v.width}, {"depth", v.depth}, {"heads", v.heads},
                           {"mlp", v.mlp}, {"class_token", v.class_token}, {"registers", v.registers},
                           {"layerscale", v.layerscale}, {"mean", v.mean}, {"std", v.std}});
  const auto& l = c.llm;
  j["llm"] = {{"vocab", l.vocab}, {"hidden", l.hidden}, {"layers", l.layers}, {"heads", l.heads},
              {"ffn", l.ffn}, {"rope_theta", l.rope_theta}, {"rms_eps", l.rms_eps},
              {"n_action_queries", l.n_action_queries}, {"max_instruction_tokens", l.max_instruction_tokens}};
  const auto& m = c.memory;
  j["memory"] = {{"n_short_tokens", m.n_short_tokens}, {"capacity", m.capacity}, {"top_k", m.top_k},
                 {"n_query_slots", m.n_query_slots}, {"n_short_latents", m.n_short_latents},
                 {"n_long_latents", m.n_long_latents}, {"heads", m.heads}, {"mlp_ratio", m.mlp_ratio},
                 {"blocks", m.blocks}, {"use_short", m.use_short}, {"use_long", m.use_long},
                 {"consumer", MemoryConsumerName(m.consumer)}};
  if (m.time_code != 0) j["memory"]["time_code"] = m.time_code;
  if (m.curator_residual) j["memory"]["curator_residual"] = true;
  if (m.gated) j["memory"]["gate"] = "tanh";
  const auto& a = c.action_expert;
  j["action_expert"] = {{"hidden", a.hidden}, {"depth", a.depth}, {"heads", a.heads}, {"horizon", a.horizon},
                        {"action_dim", a.action_dim}, {"train_steps", a.train_steps},
                        {"inference_steps", a.inference_steps}, {"cfg_scale", a.cfg_scale}};
  // Written only when they say something: a checkpoint without them reads
  // back unchanged (no state token, delta actions).
  if (c.state.dim() > 0) j["state"] = {{"names", c.state.names}, {"units", c.state.units}};
  if (!c.action_space.IsDefault())
    j["action_space"] = {{"representation", ActionRepresentationName(c.action_space.representation)},
                         {"names", c.action_space.names}, {"units", c.action_space.units}};
  return j.dump(2);
}

ParameterBreakdown ParameterCount(const ModelConfig& c) {
  ParameterBreakdown p;
  const int grid = c.GridSize();
  const long long np = static_cast<long long>(grid) * grid;
  for (const auto& v : c.vision) {
    nn::BlockOptions o;
    o.dim = v.width;
    o.heads = v.heads;
    o.mlp_hidden = v.mlp;
    o.layerscale = v.layerscale;
    const long long w = v.width;
    long long n = w * 3 * v.patch * v.patch + w;          // patch_embed (conv as Linear)
    n += (np + (v.class_token ? 1 : 0)) * w;             // pos_embed
    n += (v.class_token ? w : 0) + v.registers * w;      // cls_token, reg_token
    n += v.depth * nn::BlockParameterCount(o);
    p.vision += n;
  }
  const long long F = c.VisionFeatureDim(), C = c.llm.hidden;
  p.projector = (F * 4 * F + 4 * F) + (4 * F * C + C) + (C * C + C);
  const long long ffn = c.llm.ffn;
  p.llm = c.llm.vocab * C + c.llm.layers * (4 * C * C + 3 * C * ffn + 2 * C + (c.memory.gated ? c.llm.heads : 0)) + C;
  p.weaver = 2 * C + static_cast<long long>(c.llm.n_action_queries) * C;
  // Memory modules, the layout of training/lamem_ref/memory.py and
  // services/memory/memory_dims.cc (MemoryParameterCount; its test checks
  // the two agree): seeker and each condenser are `blocks` pre-LN blocks at
  // width C plus a final LayerNorm; the seeker has K_q query slots; each
  // condenser has its latent slots and an output Linear(C, C); the curator
  // C_s is an SE bottleneck C -> C/4 (squeeze C/16) -> C. raw_retrieval and
  // weaver_raw have no condensers (training/lamem_train/build_model.py).
  const auto consumption = MemoryConsumption::Create(c);
  {
    const auto& m = c.memory;
    const bool condensers = consumption->Condenses();
    if (m.use_short || m.use_long) {
      nn::BlockOptions o;
      o.dim = static_cast<int>(C);
      o.heads = m.heads > 0 ? m.heads : 1;
      o.mlp_hidden = static_cast<int>(C * m.mlp_ratio);
      const long long per_stack = m.blocks * nn::BlockParameterCount(o) + 2 * C;
      const long long R = C / 4, S = C / 16 > 0 ? C / 16 : 1;
      p.memory = per_stack + m.n_query_slots * C;
      if (m.use_short) p.memory += (C * R + R) + (R * S + S) + (S * R + R) + (R * C + C);
      if (m.use_short && condensers) p.memory += per_stack + m.n_short_latents * C + C * C + C;
      if (m.use_long && condensers) p.memory += per_stack + m.n_long_latents * C + C * C + C;
    }
  }
  {
    const auto& a = c.action_expert;
    const long long H = a.hidden;
    nn::BlockOptions o;
    o.dim = a.hidden;
    o.heads = a.heads;
    o.mlp_hidden = 4 * a.hidden;
    o.norm_affine = false;
    long long n = a.action_dim * H + H;                      // x_embedder
    n += 256 * H + H + H * H + H;                            // t_embedder.mlp
    n += C * H + H;                                          // z_embedder.linear
    n += static_cast<long long>(c.llm.n_action_queries) * C;  // z_embedder.uncondition (null condition)
    n += (c.llm.n_action_queries + a.horizon) * H;           // positional_embedding
    n += a.depth * nn::BlockParameterCount(o);
    n += H * a.action_dim + a.action_dim;                    // final_layer.linear
    p.action_expert = n;
    // Table-4 ablations: policy_memory.embed Linear(C, H) and one position per slot.
    if (!consumption->Weaves()) p.policy_memory = C * H + H + consumption->PolicySlots() * H;
  }
  // state_projector: Linear(S, C) (the state token s_t).
  if (c.StateDim() > 0) p.state_projector = C * c.StateDim() + C;
  p.total = p.vision + p.projector + p.llm + p.weaver + p.memory + p.action_expert + p.policy_memory +
            p.state_projector;
  return p;
}

std::string ModelConfig::Summary() const {
  std::string s = note.substr(0, note.find('\n'));
  size_t open = 0;
  while ((open = s.find(" (", open)) != std::string::npos) {
    const size_t close = s.find(')', open);
    if (close == std::string::npos) break;
    if (s.compare(open + 2, 9, "training/") == 0) {
      s.erase(open, close + 1 - open);
    } else {
      open += 2;
    }
  }
  if (size_t stop = s.find(". "); stop != std::string::npos) s.erase(stop + 1);
  return s;
}

}  // namespace lamem

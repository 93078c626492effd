#include "tools/lamem_inspect_format.h"

#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <limits>

#include "common/status.h"
#include "common/transport/message_types.h"
#include "common/transport/topics.h"

namespace lamem::inspect {
namespace {

// Element i of a readable tensor as a double.
double At(const Tensor& t, size_t i) {
  const uint8_t* p = t.data.data();
  switch (t.dtype) {
    case DType::kF32: {
      float f;
      std::memcpy(&f, p + 4 * i, 4);
      return f;
    }
    case DType::kF16: {
      uint16_t h;
      std::memcpy(&h, p + 2 * i, 2);
      return HalfToFloat(h);
    }
    case DType::kBF16: {
      uint16_t b;
      std::memcpy(&b, p + 2 * i, 2);
      return BFloat16ToFloat(b);
    }
    case DType::kU8: return p[i];
    case DType::kI32: {
      int32_t v;
      std::memcpy(&v, p + 4 * i, 4);
      return v;
    }
  }
  return 0;
}

// Short decimal: 4 significant digits, like an operator reads a log.
std::string Num(double v) {
  char buf[32];
  std::snprintf(buf, sizeof buf, "%.4g", v);
  return buf;
}

std::string Quote(const std::string& s) {
  std::string out = "\"";
  for (char c : s) {
    if (c == '"' || c == '\\') out += '\\';
    if (c == '\n') { out += "\\n"; continue; }
    out += c;
  }
  return out + "\"";
}

template <class V>
std::string List(const std::vector<V>& v, size_t max_items = 16) {
  std::string s = "[";
  for (size_t i = 0; i < v.size() && i < max_items; ++i) {
    if (i) s += ",";
    if constexpr (std::is_floating_point_v<V>) s += Num(v[i]);
    else s += std::to_string(v[i]);
  }
  if (v.size() > max_items) s += ",...(" + std::to_string(v.size()) + ")";
  return s + "]";
}

// v rounded to `digits` significant decimal digits, so JSON shows 0.208 and
// not the float's double expansion 0.20800000429153442.
double Round(double v, int digits) {
  char buf[40];
  std::snprintf(buf, sizeof buf, "%.*g", digits, v);
  return std::strtod(buf, nullptr);
}

// A float as JSON: a number (9 significant digits: every float round-trips),
// or the string "NaN"/"Inf"/"-Inf" (JSON has no such numbers).
Json FloatJson(double v) {
  if (std::isnan(v)) return "NaN";
  if (std::isinf(v)) return v > 0 ? "Inf" : "-Inf";
  return Round(v, 9);
}

const char* ImageFormatName(uint8_t f) {
  switch (static_cast<msg::ImageFormat>(f)) {
    case msg::ImageFormat::kRawRgb8: return "raw_rgb8";
    case msg::ImageFormat::kPng: return "png";
    case msg::ImageFormat::kJpeg: return "jpeg";
  }
  return "unknown";
}

const char* CommandName(uint8_t c) {
  switch (static_cast<msg::EpisodeCommand>(c)) {
    case msg::EpisodeCommand::kStart: return "start";
    case msg::EpisodeCommand::kReset: return "reset";
    case msg::EpisodeCommand::kEnd: return "end";
  }
  return "unknown";
}

const char* RepresentationName(uint8_t r) {
  switch (static_cast<msg::ActionRepresentation>(r)) {
    case msg::ActionRepresentation::kDelta: return "delta";
    case msg::ActionRepresentation::kAbsolute: return "absolute";
  }
  return "unknown";
}

std::string Base64(const std::vector<uint8_t>& b) {
  static const char* kAlphabet = "ABCDEFGHIJKLMNOPQRSTUVWXYZabcdefghijklmnopqrstuvwxyz0123456789+/";
  std::string out;
  out.reserve((b.size() + 2) / 3 * 4);
  for (size_t i = 0; i < b.size(); i += 3) {
    uint32_t v = uint32_t(b[i]) << 16;
    if (i + 1 < b.size()) v |= uint32_t(b[i + 1]) << 8;
    if (i + 2 < b.size()) v |= b[i + 2];
    out += kAlphabet[(v >> 18) & 63];
    out += kAlphabet[(v >> 12) & 63];
    out += i + 1 < b.size() ? kAlphabet[(v >> 6) & 63] : '=';
    out += i + 2 < b.size() ? kAlphabet[v & 63] : '=';
  }
  return out;
}

std::string Head(const char* type, int64_t ep, int32_t step) {
  return std::string(type) + " ep=" + std::to_string(ep) + " step=" + std::to_string(step);
}

Json UnitsJson(const std::vector<msg::VaultUnitInfo>& units) {
  Json a = Json::array();
  for (const auto& u : units)
    a.push_back({{"unit_id", u.unit_id}, {"first_step", u.first_step}, {"last_step", u.last_step},
                 {"merged_count", u.merged_count}, {"next_key_cosine", FloatJson(u.next_key_cosine)}});
  return a;
}

// "12:0-5x6" per unit: id, step range, merged count.
std::string UnitsLine(const std::vector<msg::VaultUnitInfo>& units) {
  std::string s = "[";
  for (size_t i = 0; i < units.size(); ++i) {
    const auto& u = units[i];
    if (i) s += " ";
    if (i == 12 && units.size() > 13) {
      s += "...(" + std::to_string(units.size()) + ")";
      break;
    }
    s += std::to_string(u.unit_id) + ":" + std::to_string(u.first_step) + "-" + std::to_string(u.last_step) + "x" +
         std::to_string(u.merged_count);
  }
  return s + "]";
}

}  // namespace

const char* ShortDTypeName(DType d) {
  switch (d) {
    case DType::kF32: return "f32";
    case DType::kF16: return "f16";
    case DType::kBF16: return "bf16";
    case DType::kU8: return "u8";
    case DType::kI32: return "i32";
  }
  return "?";
}

TensorStats ComputeStats(const Tensor& t) {
  TensorStats s;
  if (!IsKnownDType(static_cast<uint8_t>(t.dtype))) {
    s.problem = "unknown dtype code " + std::to_string(static_cast<int>(t.dtype));
    return s;
  }
  if (!t.ConsistentSize()) {
    s.problem = std::to_string(t.data.size()) + " bytes for " + std::to_string(t.NumElements()) + " elements";
    return s;
  }
  s.readable = true;
  s.elements = t.NumElements();
  double lo = std::numeric_limits<double>::infinity(), hi = -lo, sum = 0;
  size_t finite = 0;
  for (size_t i = 0; i < s.elements; ++i) {
    const double v = At(t, i);
    if (!std::isfinite(v)) {
      if (s.first_nonfinite < 0) s.first_nonfinite = static_cast<int64_t>(i);
      ++s.nonfinite;
      continue;
    }
    lo = std::min(lo, v);
    hi = std::max(hi, v);
    sum += v;
    ++finite;
  }
  if (finite > 0) {
    s.min = lo;
    s.max = hi;
    s.mean = sum / static_cast<double>(finite);
  }
  return s;
}

std::string SummarizeTensor(const Tensor& t) {
  const TensorStats s = ComputeStats(t);
  std::string out = std::string(ShortDTypeName(t.dtype)) + t.ShapeString();
  if (!s.readable) return out + " UNREADABLE: " + s.problem;
  if (s.elements == 0) return out + " empty";
  if (s.nonfinite < s.elements) out += " min=" + Num(s.min) + " max=" + Num(s.max) + " mean=" + Num(s.mean);
  if (s.nonfinite == 0) return out + " finite";
  return out + " NaN/Inf at index " + std::to_string(s.first_nonfinite) + " (" + std::to_string(s.nonfinite) +
         " non-finite)";
}

Json TensorJson(const Tensor& t, bool full) {
  const TensorStats s = ComputeStats(t);
  Json j;
  j["dtype"] = ShortDTypeName(t.dtype);
  j["shape"] = t.shape;
  if (!s.readable) {
    j["error"] = s.problem;
    return j;
  }
  // A summary for people: 7 significant digits.
  j["min"] = Round(s.min, 7);
  j["max"] = Round(s.max, 7);
  j["mean"] = Round(s.mean, 7);
  j["finite"] = s.nonfinite == 0;
  if (s.nonfinite > 0) {
    j["first_nonfinite"] = s.first_nonfinite;
    j["nonfinite"] = s.nonfinite;
  }
  if (full) {
    Json d = Json::array();
    const bool integral = t.dtype == DType::kU8 || t.dtype == DType::kI32;
    for (size_t i = 0; i < s.elements; ++i)
      d.push_back(integral ? Json(static_cast<int64_t>(At(t, i))) : FloatJson(At(t, i)));
    j["data"] = std::move(d);
  }
  return j;
}

std::string FormatLine(const msg::Observation& m) {
  return Head("Observation", m.episode_id, m.step) + " seed=" + std::to_string(m.seed) + " image=" +
         ImageFormatName(m.image_format) + " " + std::to_string(m.width) + "x" + std::to_string(m.height) + " " +
         std::to_string(m.image.size()) + "B state=" + List(m.state) + " instruction=" + Quote(m.instruction);
}

std::string FormatLine(const msg::EncodedObservation& m) {
  return Head("EncodedObservation", m.episode_id, m.step) + " seed=" + std::to_string(m.seed) +
         " visual_tokens=" + SummarizeTensor(m.visual_tokens) +
         " instruction_tokens=" + SummarizeTensor(m.instruction_tokens) +
         " state_tokens=" + SummarizeTensor(m.state_tokens);
}

std::string FormatLine(const msg::MemoryTokens& m) {
  const auto& t = m.trace;
  return Head("MemoryTokens", m.episode_id, m.step) + " memory_short=" + SummarizeTensor(m.memory_short) +
         " memory_long=" + SummarizeTensor(m.memory_long) + " short_ids=" + List(t.short_unit_ids) +
         " short_scores=" + List(t.short_scores) + " short_vault=" + std::to_string(t.short_vault_size) +
         " long_ids=" + List(t.long_unit_ids) + " long_scores=" + List(t.long_scores) +
         " long_vault=" + std::to_string(t.long_vault_size);
}

std::string FormatLine(const msg::ActionTokens& m) {
  return Head("ActionTokens", m.episode_id, m.step) + " seed=" + std::to_string(m.seed) +
         " action_tokens=" + SummarizeTensor(m.action_tokens) + " memory_short=" + SummarizeTensor(m.memory_short) +
         " memory_long=" + SummarizeTensor(m.memory_long);
}

std::string FormatLine(const msg::ActionChunk& m) {
  return Head("ActionChunk", m.episode_id, m.step) + " representation=" + RepresentationName(m.representation) +
         "(" + std::to_string(m.representation) + ") actions=" + SummarizeTensor(m.actions);
}

std::string FormatLine(const msg::EpisodeControl& m) {
  return "EpisodeControl ep=" + std::to_string(m.episode_id) + " command=" + CommandName(m.command) +
         " seed=" + std::to_string(m.seed) + " task=" + Quote(m.task) + " instruction=" + Quote(m.instruction);
}

std::string FormatLine(const msg::ServiceError& m) {
  return Head("ServiceError", m.episode_id, m.step) + " stage=" + m.stage + " code=" +
         ErrorCodeName(static_cast<ErrorCode>(m.code)) + "(" + std::to_string(m.code) + ") message=" +
         Quote(m.message);
}

std::string FormatLine(const msg::VaultState& m) {
  return "VaultState ep=" + std::to_string(m.episode_id) + " last_step=" + std::to_string(m.last_step) +
         (m.open ? " open" : " closed") + " capacity=" + std::to_string(m.capacity) +
         " short=" + std::to_string(m.short_units.size()) + " units (" + std::to_string(m.short_merges) +
         " merges) " + UnitsLine(m.short_units) + " long=" + std::to_string(m.long_units.size()) + " units (" +
         std::to_string(m.long_merges) + " merges) " + UnitsLine(m.long_units);
}

std::string FormatLine(const msg::Heartbeat& m) {
  return "Heartbeat service=" + m.service + " instance=" + std::to_string(m.instance_id) +
         (m.ready ? " ready" : " not-ready") + " vendor=" + m.vendor + " version=" + m.version +
         " model=" + m.model_id + " load=" + Num(m.load) + " handled=" + std::to_string(m.handled) +
         " errors=" + std::to_string(m.errors);
}

std::string FormatLine(const msg::MemorySync& m) {
  return "MemorySync ep=" + std::to_string(m.episode_id) + " shard=" + std::to_string(m.shard) + "/" +
         std::to_string(m.num_shards) + " replica=" + std::to_string(m.replica) + " requester=" +
         std::to_string(m.requester) + (m.found ? " found" : " not-found") + " last_step=" +
         std::to_string(m.last_step) + " snapshot_bytes=" + std::to_string(m.snapshot.size());
}

Json ToJson(const msg::RetrievalTrace& t) {
  Json s = Json::array(), l = Json::array();
  for (float v : t.short_scores) s.push_back(FloatJson(v));
  for (float v : t.long_scores) l.push_back(FloatJson(v));
  return {{"short_unit_ids", t.short_unit_ids}, {"short_scores", s}, {"short_vault_size", t.short_vault_size},
          {"long_unit_ids", t.long_unit_ids},   {"long_scores", l},  {"long_vault_size", t.long_vault_size}};
}

Json ToJson(const msg::Observation& m, bool full) {
  Json j = {{"type", "Observation"}, {"episode_id", m.episode_id}, {"step", m.step}, {"stamp_ns", m.stamp_ns},
            {"seed", m.seed}, {"instruction", m.instruction}, {"image_format", ImageFormatName(m.image_format)},
            {"width", m.width}, {"height", m.height}, {"image_bytes", m.image.size()}};
  Json state = Json::array();
  for (float v : m.state) state.push_back(FloatJson(v));
  j["state"] = std::move(state);
  if (full) j["image_base64"] = Base64(m.image);
  return j;
}

Json ToJson(const msg::EncodedObservation& m, bool full) {
  return {{"type", "EncodedObservation"}, {"episode_id", m.episode_id}, {"step", m.step},
          {"stamp_ns", m.stamp_ns}, {"seed", m.seed}, {"visual_tokens", TensorJson(m.visual_tokens, full)},
          {"instruction_tokens", TensorJson(m.instruction_tokens, full)},
          {"state_tokens", TensorJson(m.state_tokens, full)}};
}

Json ToJson(const msg::MemoryTokens& m, bool full) {
  return {{"type", "MemoryTokens"}, {"episode_id", m.episode_id}, {"step", m.step}, {"stamp_ns", m.stamp_ns},
          {"memory_short", TensorJson(m.memory_short, full)}, {"memory_long", TensorJson(m.memory_long, full)},
          {"trace", ToJson(m.trace)}};
}

Json ToJson(const msg::ActionTokens& m, bool full) {
  return {{"type", "ActionTokens"}, {"episode_id", m.episode_id}, {"step", m.step}, {"stamp_ns", m.stamp_ns},
          {"seed", m.seed}, {"action_tokens", TensorJson(m.action_tokens, full)},
          {"memory_short", TensorJson(m.memory_short, full)}, {"memory_long", TensorJson(m.memory_long, full)}};
}

Json ToJson(const msg::ActionChunk& m, bool full) {
  return {{"type", "ActionChunk"}, {"episode_id", m.episode_id}, {"step", m.step}, {"stamp_ns", m.stamp_ns},
          {"representation", RepresentationName(m.representation)}, {"actions", TensorJson(m.actions, full)}};
}

Json ToJson(const msg::EpisodeControl& m, bool) {
  return {{"type", "EpisodeControl"}, {"episode_id", m.episode_id}, {"command", CommandName(m.command)},
          {"stamp_ns", m.stamp_ns}, {"seed", m.seed}, {"instruction", m.instruction}, {"task", m.task}};
}

Json ToJson(const msg::ServiceError& m, bool) {
  return {{"type", "ServiceError"}, {"episode_id", m.episode_id}, {"step", m.step}, {"stamp_ns", m.stamp_ns},
          {"stage", m.stage}, {"code", m.code}, {"code_name", ErrorCodeName(static_cast<ErrorCode>(m.code))},
          {"message", m.message}};
}

Json ToJson(const msg::VaultState& m, bool) {
  return {{"type", "VaultState"}, {"episode_id", m.episode_id}, {"last_step", m.last_step},
          {"stamp_ns", m.stamp_ns}, {"open", m.open}, {"capacity", m.capacity}, {"short_merges", m.short_merges},
          {"long_merges", m.long_merges}, {"short_units", UnitsJson(m.short_units)},
          {"long_units", UnitsJson(m.long_units)}};
}

Json ToJson(const msg::Heartbeat& m, bool) {
  return {{"type", "Heartbeat"}, {"instance_id", m.instance_id}, {"stamp_ns", m.stamp_ns},
          {"service", m.service}, {"version", m.version}, {"model_id", m.model_id}, {"vendor", m.vendor},
          {"ready", m.ready}, {"load", FloatJson(m.load)}, {"handled", m.handled}, {"errors", m.errors}};
}

Json ToJson(const msg::MemorySync& m, bool full) {
  Json j = {{"type", "MemorySync"}, {"episode_id", m.episode_id}, {"stamp_ns", m.stamp_ns},
            {"requester", m.requester}, {"shard", m.shard}, {"num_shards", m.num_shards}, {"replica", m.replica},
            {"last_step", m.last_step}, {"found", m.found}, {"snapshot_bytes", m.snapshot.size()}};
  if (full) j["snapshot_base64"] = Base64(m.snapshot);
  return j;
}

bool KindOfTopic(const std::string& topic, transport::MsgKind* kind, transport::Qos* qos) {
  using transport::MsgKind;
  struct Row {
    topics::TopicSpec spec;
    MsgKind kind;
  };
  // Pairs each topic of topics.h with the type its table comment names.
  static const Row kRows[] = {
      {topics::kObservation, MsgKind::kObservation},
      {topics::kEncodedObservation, MsgKind::kEncodedObservation},
      {topics::kMemoryTokens, MsgKind::kMemoryTokens},
      {topics::kActionTokens, MsgKind::kActionTokens},
      {topics::kActionChunk, MsgKind::kActionChunk},
      {topics::kEpisodeControl, MsgKind::kEpisodeControl},
      {topics::kServiceError, MsgKind::kServiceError},
      {topics::kVaultState, MsgKind::kVaultState},
      {topics::kHeartbeat, MsgKind::kHeartbeat},
      {topics::kMemorySyncRequest, MsgKind::kMemorySync},
      {topics::kMemorySync, MsgKind::kMemorySync},
  };
  for (const Row& r : kRows) {
    if (topic != r.spec.name) continue;
    *kind = r.kind;
    *qos = r.spec.qos;
    return true;
  }
  return false;
}

bool ParseKind(const std::string& name, transport::MsgKind* kind) {
  bool found = false;
  transport::ForEachMessageType([&](auto tag) {
    using T = typename decltype(tag)::type;
    const transport::MsgKind k = transport::KindOf<T>::value;
    if (name == transport::ShortTypeName(k) || name == transport::WireTypeName(k)) {
      *kind = k;
      found = true;
    }
  });
  return found;
}

}  // namespace lamem::inspect

// How lamem-inspect prints messages: one text line per sample, or JSON.
//
// Tensors are summarised, never dumped (unless JSON with full=true): dtype,
// shape, min/max/mean over the finite elements and a finite check that names
// the first NaN/Inf, which is what an operator chasing a diverging stage
// needs first. A tensor whose byte count disagrees with its shape, or whose
// dtype code is unknown, is reported as such instead of being read.
// Pure functions; thread-safe.
#pragma once

#include <cstdint>
#include <string>

#include <nlohmann/json.hpp>

#include "common/messages.h"
#include "common/transport/transport.h"

namespace lamem::inspect {

using Json = nlohmann::ordered_json;

struct TensorStats {
  bool readable = false;       // known dtype and data.size() matches the shape
  std::string problem;         // why not readable ("" when readable)
  size_t elements = 0;
  size_t nonfinite = 0;        // NaN or +-Inf elements
  int64_t first_nonfinite = -1;  // flat index of the first one, -1 if none
  double min = 0, max = 0, mean = 0;  // over finite elements (0 when there are none)
};

TensorStats ComputeStats(const Tensor& t);
const char* ShortDTypeName(DType d);  // "f32", "f16", "bf16", "u8", "i32", "?"

// "f32[16,7] min=-1.25 max=3 mean=0.0417 finite"
// "f16[2,3] min=0 max=5 mean=2 NaN/Inf at index 4 (1 non-finite)"
std::string SummarizeTensor(const Tensor& t);
// {"dtype","shape","min","max","mean","finite","first_nonfinite","nonfinite"}
// plus "data" (every element as a number; NaN/Inf as strings) when full.
Json TensorJson(const Tensor& t, bool full);

// One line, starting with the short type name ("MemoryTokens ep=3 step=7 ...").
std::string FormatLine(const msg::Observation& m);
std::string FormatLine(const msg::EncodedObservation& m);
std::string FormatLine(const msg::MemoryTokens& m);
std::string FormatLine(const msg::ActionTokens& m);
std::string FormatLine(const msg::ActionChunk& m);
std::string FormatLine(const msg::EpisodeControl& m);
std::string FormatLine(const msg::ServiceError& m);
std::string FormatLine(const msg::VaultState& m);
std::string FormatLine(const msg::Heartbeat& m);
std::string FormatLine(const msg::MemorySync& m);

// Every field; tensors via TensorJson(full), the image as its size (or
// base64 when full).
Json ToJson(const msg::Observation& m, bool full);
Json ToJson(const msg::EncodedObservation& m, bool full);
Json ToJson(const msg::MemoryTokens& m, bool full);
Json ToJson(const msg::ActionTokens& m, bool full);
Json ToJson(const msg::ActionChunk& m, bool full);
Json ToJson(const msg::EpisodeControl& m, bool full);
Json ToJson(const msg::ServiceError& m, bool full);
Json ToJson(const msg::VaultState& m, bool full);
Json ToJson(const msg::Heartbeat& m, bool full);
Json ToJson(const msg::MemorySync& m, bool full);
Json ToJson(const msg::RetrievalTrace& t);

// The message kind of a lamem topic of common/transport/topics.h, or false
// for a topic that is not in the table. ParseKind accepts a short type name
// ("MemoryTokens") or a wire type name ("lamem::wire::MemoryTokens").
bool KindOfTopic(const std::string& topic, transport::MsgKind* kind, transport::Qos* qos);
bool ParseKind(const std::string& name, transport::MsgKind* kind);

}  // namespace lamem::inspect

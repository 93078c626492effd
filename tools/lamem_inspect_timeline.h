// Retrieval timelines: which past steps the memory read at each step.
//
// Source: a trace file written by `lamem-inspect record` (JSON lines):
//   {"kind":"header","format":"lamem-retrieval-trace","version":1}
//   {"kind":"tokens","episode_id":E,"step":t,"stamp_ns":..,"trace":{RetrievalTrace fields}}
//   {"kind":"vault","episode_id":E,"last_step":t,"short_units":[{unit_id,first_step,last_step,merged_count}],
//    "long_units":[...]}
// MemoryTokens carry only unit ids and scores; the step range of each unit
// comes from the VaultState samples recorded alongside (a unit id names one
// exact content for the life of an episode, vault.h, so any state that lists
// it gives its range). The vault store is not a source: it keeps only the
// last reply per episode.
//
// Rendering (OpenCV): one panel per vault (short-term left, long-term right),
// x = current step t, y = past step, a vertical bar over each retrieved
// unit's step range with a dot at its middle, colour = score (viridis, one
// scale for both panels, legend on the right). Pure functions; thread-safe.
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include <opencv2/core.hpp>

#include "common/messages.h"
#include "common/status.h"
#include "tools/lamem_inspect_format.h"

namespace lamem::inspect {

inline constexpr const char* kTraceFormat = "lamem-retrieval-trace";

// The JSON lines `record` writes.
Json TraceHeaderJson();
Json TraceLineJson(const msg::MemoryTokens& m);
Json TraceLineJson(const msg::VaultState& v);

struct RetrievedUnit {
  int32_t unit_id = 0;
  float score = 0;
  bool resolved = false;  // step range known from a recorded VaultState
  int32_t first_step = 0, last_step = 0;
};

struct TimelineStep {
  int32_t step = 0;
  std::vector<RetrievedUnit> short_units, long_units;
};

struct Timeline {
  int64_t episode_id = 0;
  std::vector<TimelineStep> steps;  // ascending step; a re-sent step keeps its last trace
  int unresolved = 0;               // retrieved units without a known step range (not drawn)
  int32_t max_step = 0;             // largest current or past step, the axes' extent
  float min_score = 0, max_score = 0;
};

// Episodes present in a trace file, ascending.
Status ListTraceEpisodes(const std::string& path, std::vector<int64_t>* episodes);
// kNotFound when the file or the episode is missing; kCorruptData with the
// line number for a malformed line; kInvalidArgument for a vault store
// (SQLite) file, naming the record route instead.
Status LoadTimeline(const std::string& path, int64_t episode, Timeline* out);
// A BGR image of exactly width x height (each >= 200 and <= 8000, else
// kInvalidArgument).
Status RenderTimeline(const Timeline& t, int width, int height, cv::Mat* out);

}  // namespace lamem::inspect

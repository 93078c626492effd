// `lamem-inspect timeline <trace.jsonl> --episode ID --out timeline.png`.
#include "tools/lamem_inspect_timeline.h"

#include <algorithm>
#include <cmath>
#include <cstring>
#include <fstream>
#include <iostream>
#include <map>
#include <set>

#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include "tools/lamem_inspect_cli.h"

namespace lamem::inspect {
namespace {

Json UnitsJson(const std::vector<msg::VaultUnitInfo>& units) {
  Json a = Json::array();
  for (const auto& u : units)
    a.push_back({{"unit_id", u.unit_id}, {"first_step", u.first_step}, {"last_step", u.last_step},
                 {"merged_count", u.merged_count}});
  return a;
}

// A score as recorded: a number, or "NaN"/"Inf"/"-Inf" (see FloatJson).
float ScoreOf(const Json& j) {
  if (j.is_number()) return j.get<float>();
  const std::string s = j.get<std::string>();
  if (s == "Inf") return INFINITY;
  if (s == "-Inf") return -INFINITY;
  if (s == "NaN") return NAN;
  throw std::runtime_error("bad score '" + s + "'");
}

bool IsSqliteFile(const std::string& path) {
  std::ifstream f(path, std::ios::binary);
  char head[16] = {};
  f.read(head, sizeof head);
  return f.gcount() == 16 && std::memcmp(head, "SQLite format 3", 16) == 0;
}

using Range = std::pair<int32_t, int32_t>;
using UnitMap = std::map<std::pair<int, int32_t>, Range>;  // (vault 0 short / 1 long, unit id) -> steps

// Reads every line of a trace file, calling f(line_number, json) for each
// record after the header. Errors carry the line number.
template <class F>
Status ForEachRecord(const std::string& path, F&& f) {
  if (IsSqliteFile(path))
    return {ErrorCode::kInvalidArgument,
            path + " is a vault store; it keeps only the last reply per episode, so it holds no timeline. Record "
                   "one with `lamem-inspect record --out trace.jsonl` while the episode runs"};
  std::ifstream in(path);
  if (!in) return {ErrorCode::kNotFound, "cannot open " + path};
  std::string line;
  int n = 0;
  bool header = false;
  while (std::getline(in, line)) {
    ++n;
    if (line.empty()) continue;
    const Json j = Json::parse(line, nullptr, /*allow_exceptions=*/false);
    const std::string where = path + ":" + std::to_string(n) + ": ";
    if (j.is_discarded() || !j.is_object()) return {ErrorCode::kCorruptData, where + "not a JSON object"};
    try {
      if (!header) {
        if (j.value("kind", "") != "header" || j.value("format", "") != kTraceFormat)
          return {ErrorCode::kCorruptData, where + "not a lamem retrieval trace (no header line)"};
        if (j.at("version").get<int>() != 1)
          return {ErrorCode::kCorruptData, where + "trace version " + j.at("version").dump() + ", expected 1"};
        header = true;
        continue;
      }
      LAMEM_RETURN_IF_ERROR(f(where, j));
    } catch (const std::exception& e) {
      return {ErrorCode::kCorruptData, where + e.what()};
    }
  }
  if (!header) return {ErrorCode::kCorruptData, path + ": empty, not a lamem retrieval trace"};
  return Status::Ok();
}

std::vector<RetrievedUnit> ReadUnits(const Json& ids, const Json& scores) {
  if (!ids.is_array() || !scores.is_array() || ids.size() != scores.size())
    throw std::runtime_error("unit ids and scores differ in length");
  std::vector<RetrievedUnit> out;
  for (size_t i = 0; i < ids.size(); ++i) {
    RetrievedUnit u;
    u.unit_id = ids[i].get<int32_t>();
    u.score = ScoreOf(scores[i]);
    out.push_back(u);
  }
  return out;
}

// --- rendering ---------------------------------------------------------------

// A tick spacing of 1, 2 or 5 x 10^k giving at most ~8 ticks over [0, extent].
int TickStep(int extent) {
  for (int base = 1;; base *= 10)
    for (int m : {1, 2, 5})
      if (extent / (base * m) <= 8) return base * m;
}

cv::Vec3b Viridis(double x) {  // x in [0, 1]
  static const cv::Mat lut = [] {
    cv::Mat gray(256, 1, CV_8UC1);
    for (int i = 0; i < 256; ++i) gray.at<uint8_t>(i) = static_cast<uint8_t>(i);
    cv::Mat colour;
    cv::applyColorMap(gray, colour, cv::COLORMAP_VIRIDIS);
    return colour;
  }();
  const int i = std::clamp(static_cast<int>(std::lround(x * 255)), 0, 255);
  return lut.at<cv::Vec3b>(i);
}

void Text(cv::Mat& img, const std::string& s, cv::Point at, double scale = 0.45, int thickness = 1) {
  cv::putText(img, s, at, cv::FONT_HERSHEY_SIMPLEX, scale, cv::Scalar(30, 30, 30), thickness, cv::LINE_AA);
}

std::string Score(double v) {
  char buf[32];
  std::snprintf(buf, sizeof buf, "%.3f", v);
  return buf;
}

struct Panel {
  cv::Rect box;
  int32_t extent;  // steps 0..extent-1 on both axes
  double X(double step) const { return box.x + (step + 0.5) / extent * box.width; }
  double Y(double step) const { return box.y + box.height - (step + 0.5) / extent * box.height; }
};

void DrawPanel(cv::Mat& img, const Panel& p, const std::string& title, const Timeline& t, bool is_long) {
  const cv::Scalar axis(90, 90, 90), grid(225, 225, 225);
  // Grid and ticks.
  const int tick = TickStep(p.extent);
  for (int s = 0; s < p.extent; s += tick) {
    const int x = static_cast<int>(p.X(s)), y = static_cast<int>(p.Y(s));
    cv::line(img, {x, p.box.y}, {x, p.box.y + p.box.height}, grid, 1);
    cv::line(img, {p.box.x, y}, {p.box.x + p.box.width, y}, grid, 1);
    Text(img, std::to_string(s), {x - 4, p.box.y + p.box.height + 16}, 0.4);
    Text(img, std::to_string(s), {p.box.x - 30, y + 4}, 0.4);
  }
  // Past step == current step: memory only holds steps before t, so every
  // mark lies below this diagonal.
  cv::line(img, {static_cast<int>(p.X(-0.5)), static_cast<int>(p.Y(-0.5))},
           {static_cast<int>(p.X(p.extent - 0.5)), static_cast<int>(p.Y(p.extent - 0.5))}, cv::Scalar(200, 200, 200),
           1, cv::LINE_AA);
  cv::rectangle(img, p.box, axis, 1);
  int baseline = 0;
  const cv::Size title_size = cv::getTextSize(title, cv::FONT_HERSHEY_SIMPLEX, 0.5, 1, &baseline);
  Text(img, title, {p.box.x + (p.box.width - title_size.width) / 2, p.box.y - 8}, 0.5, 1);
  Text(img, "current step", {p.box.x + p.box.width / 2 - 45, p.box.y + p.box.height + 34}, 0.45);
  if (!is_long) Text(img, "past step", {4, p.box.y - 8}, 0.45);

  const double cell = static_cast<double>(p.box.width) / p.extent;
  const int bar = std::max(1, static_cast<int>(cell * 0.4));
  const int dot = std::max(2, std::min(6, static_cast<int>(cell * 0.35)));
  const double span = t.max_score - t.min_score;
  for (const auto& st : t.steps) {
    for (const auto& u : is_long ? st.long_units : st.short_units) {
      if (!u.resolved || !std::isfinite(u.score)) continue;
      const double norm = span > 0 ? (u.score - t.min_score) / span : 0.5;
      const cv::Vec3b c = Viridis(norm);
      const cv::Scalar colour(c[0], c[1], c[2]);
      const int x = static_cast<int>(std::lround(p.X(st.step)));
      const int y_lo = static_cast<int>(std::lround(p.Y(u.first_step)));
      const int y_hi = static_cast<int>(std::lround(p.Y(u.last_step)));
      cv::line(img, {x, y_lo}, {x, y_hi}, colour, bar, cv::LINE_8);
      const int y_mid = static_cast<int>(std::lround(p.Y(0.5 * (u.first_step + u.last_step))));
      cv::circle(img, {x, y_mid}, dot, colour, cv::FILLED, cv::LINE_AA);
    }
  }
}

void DrawLegend(cv::Mat& img, cv::Rect box, const Timeline& t) {
  for (int y = 0; y < box.height; ++y) {
    const cv::Vec3b c = Viridis(1.0 - static_cast<double>(y) / std::max(1, box.height - 1));
    cv::line(img, {box.x, box.y + y}, {box.x + box.width, box.y + y}, cv::Scalar(c[0], c[1], c[2]), 1);
  }
  cv::rectangle(img, box, cv::Scalar(90, 90, 90), 1);
  Text(img, "score", {box.x - 6, box.y - 8}, 0.45);
  Text(img, Score(t.max_score), {box.x + box.width + 4, box.y + 10}, 0.4);
  Text(img, Score(t.min_score), {box.x + box.width + 4, box.y + box.height}, 0.4);
}

// --- the subcommand ------------------------------------------------------------

struct Args {
  std::string path;
  std::string out = "timeline.png";
  int64_t episode = 0;
  bool have_episode = false;
  int width = 1400, height = 650;
};

int RunTimeline(Args a) {
  if (!a.have_episode) {
    std::vector<int64_t> eps;
    Status s = ListTraceEpisodes(a.path, &eps);
    if (!s.ok()) {
      std::cerr << "lamem-inspect: " << s.ToString() << "\n";
      return 1;
    }
    if (eps.size() != 1) {
      std::cerr << "lamem-inspect: " << a.path << " holds " << eps.size() << " episodes; pick one with --episode";
      for (size_t i = 0; i < eps.size(); ++i) std::cerr << (i ? ", " : " (") << eps[i] << (i + 1 == eps.size() ? ")" : "");
      std::cerr << "\n";
      return 2;
    }
    a.episode = eps[0];
  }
  Timeline t;
  Status s = LoadTimeline(a.path, a.episode, &t);
  cv::Mat img;
  if (s.ok()) s = RenderTimeline(t, a.width, a.height, &img);
  if (!s.ok()) {
    std::cerr << "lamem-inspect: " << s.ToString() << "\n";
    return s.code() == ErrorCode::kInvalidArgument ? 2 : 1;
  }
  bool written = false;
  try {
    written = cv::imwrite(a.out, img);
  } catch (const cv::Exception& e) {
    std::cerr << "lamem-inspect: " << e.what() << "\n";
  }
  if (!written) {
    std::cerr << "lamem-inspect: cannot write " << a.out << " (directory missing, or not a .png/.jpg name?)\n";
    return 1;
  }
  std::cout << "episode " << t.episode_id << ": " << t.steps.size() << " steps, scores " << Score(t.min_score)
            << ".." << Score(t.max_score) << " -> " << a.out << " (" << img.cols << "x" << img.rows << ")\n";
  if (t.unresolved > 0)
    std::cerr << "lamem-inspect: " << t.unresolved
              << " retrieved unit(s) had no recorded step range and are not drawn (record missed their VaultState)\n";
  return 0;
}

}  // namespace

Json TraceHeaderJson() { return {{"kind", "header"}, {"format", kTraceFormat}, {"version", 1}}; }

Json TraceLineJson(const msg::MemoryTokens& m) {
  return {{"kind", "tokens"}, {"episode_id", m.episode_id}, {"step", m.step}, {"stamp_ns", m.stamp_ns},
          {"trace", ToJson(m.trace)}};
}

Json TraceLineJson(const msg::VaultState& v) {
  return {{"kind", "vault"},    {"episode_id", v.episode_id}, {"last_step", v.last_step},
          {"open", v.open},     {"short_units", UnitsJson(v.short_units)},
          {"long_units", UnitsJson(v.long_units)}};
}

Status ListTraceEpisodes(const std::string& path, std::vector<int64_t>* episodes) {
  std::set<int64_t> ids;
  LAMEM_RETURN_IF_ERROR(ForEachRecord(path, [&](const std::string&, const Json& j) {
    if (j.at("kind").get<std::string>() == "tokens") ids.insert(j.at("episode_id").get<int64_t>());
    return Status::Ok();
  }));
  episodes->assign(ids.begin(), ids.end());
  return Status::Ok();
}

Status LoadTimeline(const std::string& path, int64_t episode, Timeline* out) {
  UnitMap ranges;
  std::map<int32_t, TimelineStep> steps;
  std::set<int64_t> others;
  LAMEM_RETURN_IF_ERROR(ForEachRecord(path, [&](const std::string& where, const Json& j) -> Status {
    const std::string kind = j.at("kind").get<std::string>();
    const int64_t ep = j.at("episode_id").get<int64_t>();
    if (kind != "tokens" && kind != "vault") return Status::Ok();  // newer record kinds: ignored
    if (ep != episode) {
      if (kind == "tokens") others.insert(ep);
      return Status::Ok();
    }
    if (kind == "vault") {
      for (int v = 0; v < 2; ++v)
        for (const auto& u : j.at(v == 0 ? "short_units" : "long_units"))
          ranges[{v, u.at("unit_id").get<int32_t>()}] = {u.at("first_step").get<int32_t>(),
                                                         u.at("last_step").get<int32_t>()};
      return Status::Ok();
    }
    TimelineStep st;
    st.step = j.at("step").get<int32_t>();
    if (st.step < 0) return {ErrorCode::kCorruptData, where + "negative step"};
    const Json& tr = j.at("trace");
    st.short_units = ReadUnits(tr.at("short_unit_ids"), tr.at("short_scores"));
    st.long_units = ReadUnits(tr.at("long_unit_ids"), tr.at("long_scores"));
    steps[st.step] = std::move(st);
    return Status::Ok();
  }));
  if (steps.empty()) {
    std::string have;
    for (int64_t e : others) have += (have.empty() ? "" : ", ") + std::to_string(e);
    return {ErrorCode::kNotFound, "no MemoryTokens of episode " + std::to_string(episode) + " in " + path +
                                      (have.empty() ? "" : " (episodes present: " + have + ")")};
  }
  Timeline t;
  t.episode_id = episode;
  bool any_score = false;
  for (auto& [step, st] : steps) {
    t.max_step = std::max(t.max_step, step);
    for (int v = 0; v < 2; ++v) {
      for (auto& u : v == 0 ? st.short_units : st.long_units) {
        auto it = ranges.find({v, u.unit_id});
        if (it == ranges.end()) {
          ++t.unresolved;
          continue;
        }
        u.resolved = true;
        u.first_step = it->second.first;
        u.last_step = it->second.second;
        t.max_step = std::max({t.max_step, u.first_step, u.last_step});
        if (!std::isfinite(u.score)) continue;
        t.min_score = any_score ? std::min(t.min_score, u.score) : u.score;
        t.max_score = any_score ? std::max(t.max_score, u.score) : u.score;
        any_score = true;
      }
    }
    t.steps.push_back(std::move(st));
  }
  *out = std::move(t);
  return Status::Ok();
}

Status RenderTimeline(const Timeline& t, int width, int height, cv::Mat* out) {
  if (width < 200 || height < 200 || width > 8000 || height > 8000)
    return {ErrorCode::kInvalidArgument, "timeline size must be 200..8000 pixels each way, got " +
                                             std::to_string(width) + "x" + std::to_string(height)};
  cv::Mat img(height, width, CV_8UC3, cv::Scalar(255, 255, 255));
  const int left = 60, right = 80, top = 50, bottom = 50, gap = 60;
  const int panel_w = (width - left - right - gap) / 2, panel_h = height - top - bottom;
  const int32_t extent = t.max_step + 1;
  Panel s{{left, top, panel_w, panel_h}, extent};
  Panel l{{left + panel_w + gap, top, panel_w, panel_h}, extent};
  Text(img, "episode " + std::to_string(t.episode_id) + " retrieval timeline (" + std::to_string(t.steps.size()) +
                " steps)",
       {left, 20}, 0.55, 1);
  DrawPanel(img, s, "short-term vault (M_short)", t, false);
  DrawPanel(img, l, "long-term vault (M_long)", t, true);
  DrawLegend(img, {width - right + 15, top, 16, panel_h}, t);
  *out = img;
  return Status::Ok();
}

void AddTimelineCommand(CLI::App& app, Runner* run) {
  auto a = std::make_shared<Args>();
  CLI::App* sub = app.add_subcommand("timeline", "render an episode's retrieval timeline (PNG) from a recorded trace");
  sub->add_option("trace", a->path, "trace file written by `lamem-inspect record`")->required();
  auto* ep = sub->add_option("--episode", a->episode, "episode id (optional when the file holds one episode)");
  sub->add_option("--out", a->out, "output image (.png)")->capture_default_str();
  sub->add_option("--width", a->width, "image width in pixels")->capture_default_str();
  sub->add_option("--height", a->height, "image height in pixels")->capture_default_str();
  sub->callback([run, a, ep] {
    a->have_episode = ep->count() > 0;
    *run = [a] { return RunTimeline(*a); };
  });
}

}  // namespace lamem::inspect

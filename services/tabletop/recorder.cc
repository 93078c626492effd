#include "services/tabletop/recorder.h"

#include <cstring>

#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include "services/tabletop/demo.pb.h"
#include "services/tabletop/expert.h"
#include "services/tabletop/renderer.h"

namespace lamem::tabletop {
namespace {

int PaletteIndex(const std::string& name) {
  const auto& p = Palette();
  for (size_t i = 0; i < p.size(); ++i)
    if (name == p[i].name) return static_cast<int>(i);
  return -1;
}

// Step.objects and Step.pixels (demo.proto) of the current world.
void DescribeScene(const World& w, const Waypoint& wp, int size, DemoStep* s) {
  for (size_t i = 0; i < w.objects.size(); ++i) {
    const Object& o = w.objects[i];
    const cv::Point2f uv = Project(o.x, o.y, o.top(), size);
    const bool held = w.gripper.held == static_cast<int>(i);
    s->objects.insert(s->objects.end(), {static_cast<float>(o.kind), static_cast<float>(PaletteIndex(o.colour)), uv.x,
                                         uv.y, o.x, o.y, o.top(), o.visible ? 1.f : 0.f, held ? 1.f : 0.f});
  }
  const Gripper& g = w.gripper;
  const cv::Point2f tip = Project(g.x, g.y, g.z, size), to = Project(wp.x, wp.y, wp.z, size);
  s->pixels = {tip.x, tip.y, to.x, to.y};
}

}  // namespace

DemoStep DescribeStep(const TabletopEnv& env, int image_size) {
  DemoStep s;
  s.rgb = env.Render(image_size);
  s.observation_state = env.State();
  s.in_intro = env.in_intro();
  const Gripper& g = env.world().gripper;
  const Waypoint w = Expert::Target(env);
  s.state = {g.x, g.y, g.z, g.open ? 1.f : 0.f, g.held >= 0 ? 1.f : 0.f, w.x, w.y, w.z, w.open ? 1.f : 0.f};
  DescribeScene(env.world(), w, image_size, &s);
  return s;
}

DemoEpisode RecordExpert(TabletopEnv& env, uint64_t expert_seed, int image_size, int horizon, int settle) {
  DemoEpisode e;
  e.task = env.Task();
  e.instruction = env.Instruction();
  e.seed = env.seed();
  e.expert_seed = expert_seed;
  e.image_size = image_size;
  e.horizon = horizon;
  Expert expert({.seed = expert_seed});
  while (!env.Done()) {
    DemoStep s = DescribeStep(env, image_size);
    s.action = expert.Act(env);
    env.Apply(s.action.data());
    e.steps.push_back(std::move(s));
  }
  // Only while something is held: where the goal is a release (pick_place,
  // stack, restore), rows after the release that rise would be averaged by
  // the ensemble into the steps before it (measured: stack 44 -> 30 of 50).
  for (int k = 0; k < settle && env.Success() && env.world().gripper.held >= 0; ++k) {
    DemoStep s = DescribeStep(env, image_size);
    s.action = expert.Act(env);
    s.after_success = true;
    env.Settle(s.action.data());  // Act's actions are valid: Settle cannot refuse them
    e.steps.push_back(std::move(s));
  }
  robot::Action rest{};
  rest[6] = env.world().gripper.open ? 1.f : 0.f;
  for (size_t t = 0; t < e.steps.size(); ++t) {
    for (int k = 0; k < horizon; ++k) {
      e.steps[t].chunk.push_back(t + k < e.steps.size() ? e.steps[t + k].action : rest);
    }
  }
  e.success = env.Success();
  return e;
}

Status DemoWriter::Open(const std::string& path, bool png, std::unique_ptr<DemoWriter>* out) {
  std::unique_ptr<DemoWriter> w(new DemoWriter());
  w->f_ = std::fopen(path.c_str(), "wb");
  if (!w->f_) return {ErrorCode::kNotFound, path + ": cannot open for writing: " + std::strerror(errno)};
  w->png_ = png;
  w->path_ = path;
  if (std::fwrite(kDemoMagic, 1, 8, w->f_) != 8) return {ErrorCode::kInternal, path + ": write failed"};
  *out = std::move(w);
  return Status::Ok();
}

DemoWriter::~DemoWriter() { Close(); }

Status DemoWriter::Close() {
  if (f_ && std::fclose(f_) != 0) {
    f_ = nullptr;
    return {ErrorCode::kInternal, path_ + ": close failed"};
  }
  f_ = nullptr;
  return Status::Ok();
}

Status DemoWriter::Write(const DemoEpisode& e) {
  if (!f_) return {ErrorCode::kInternal, path_ + ": closed"};
  pb::Episode p;
  p.set_task(e.task);
  p.set_seed(e.seed);
  p.set_expert_seed(e.expert_seed);
  p.set_instruction(e.instruction);
  p.set_image_size(e.image_size);
  p.set_image_encoding(png_ ? "png" : "rgb8");
  p.set_horizon(e.horizon);
  p.set_action_dim(7);
  p.set_success(e.success);
  for (size_t t = 0; t < e.steps.size(); ++t) {
    const DemoStep& s = e.steps[t];
    pb::Step* ps = p.add_steps();
    ps->set_t(static_cast<int32_t>(t));
    if (png_) {
      cv::Mat bgr;
      cv::cvtColor(s.rgb, bgr, cv::COLOR_RGB2BGR);
      std::vector<uint8_t> buf;
      cv::imencode(".png", bgr, buf);
      ps->set_image(buf.data(), buf.size());
    } else {
      ps->set_image(s.rgb.data, s.rgb.total() * s.rgb.elemSize());
    }
    for (float v : s.action) ps->add_action(v);
    for (const auto& row : s.chunk) for (float v : row) ps->add_chunk(v);
    ps->set_is_first(t == 0);
    ps->set_is_last(t + 1 == e.steps.size());
    ps->set_in_intro(s.in_intro);
    ps->set_after_success(s.after_success);
    for (float v : s.state) ps->add_state(v);
    for (float v : s.objects) ps->add_objects(v);
    for (float v : s.pixels) ps->add_pixels(v);
    for (float v : s.observation_state) ps->add_observation_state(v);
  }
  std::string bytes;
  if (!p.SerializeToString(&bytes)) return {ErrorCode::kInternal, "serialize failed"};
  const uint32_t n = static_cast<uint32_t>(bytes.size());
  const uint8_t le[4] = {static_cast<uint8_t>(n), static_cast<uint8_t>(n >> 8), static_cast<uint8_t>(n >> 16),
                         static_cast<uint8_t>(n >> 24)};
  if (std::fwrite(le, 1, 4, f_) != 4 || std::fwrite(bytes.data(), 1, n, f_) != n) {
    return {ErrorCode::kInternal, path_ + ": write failed"};
  }
  return Status::Ok();
}

Status ReadDemos(const std::string& path, std::vector<DemoEpisode>* out) {
  std::FILE* f = std::fopen(path.c_str(), "rb");
  if (!f) return {ErrorCode::kNotFound, path + ": cannot open: " + std::strerror(errno)};
  std::unique_ptr<std::FILE, int (*)(std::FILE*)> closer(f, std::fclose);
  char magic[8];
  if (std::fread(magic, 1, 8, f) != 8 || std::memcmp(magic, kDemoMagic, 8) != 0) {
    return {ErrorCode::kCorruptData, path + ": not a lamem demo file (bad magic)"};
  }
  for (int record = 0;; ++record) {
    uint8_t le[4];
    size_t got = std::fread(le, 1, 4, f);
    if (got == 0) break;
    if (got != 4) return {ErrorCode::kCorruptData, path + ": truncated length of record " + std::to_string(record)};
    const uint32_t n = le[0] | (le[1] << 8) | (le[2] << 16) | (static_cast<uint32_t>(le[3]) << 24);
    std::string bytes(n, '\0');
    if (std::fread(bytes.data(), 1, n, f) != n) {
      return {ErrorCode::kCorruptData, path + ": truncated record " + std::to_string(record)};
    }
    pb::Episode p;
    if (!p.ParseFromString(bytes)) return {ErrorCode::kCorruptData, path + ": record " + std::to_string(record) + " does not parse"};
    DemoEpisode e;
    e.task = p.task();
    e.seed = p.seed();
    e.expert_seed = p.expert_seed();
    e.instruction = p.instruction();
    e.image_size = p.image_size();
    e.horizon = p.horizon();
    e.success = p.success();
    const int sz = p.image_size();
    for (const auto& ps : p.steps()) {
      DemoStep s;
      if (p.image_encoding() == "png") {
        std::vector<uint8_t> buf(ps.image().begin(), ps.image().end());
        cv::Mat bgr = cv::imdecode(buf, cv::IMREAD_COLOR);
        if (bgr.empty()) return {ErrorCode::kCorruptData, path + ": bad PNG in record " + std::to_string(record)};
        cv::cvtColor(bgr, s.rgb, cv::COLOR_BGR2RGB);
      } else {
        if (ps.image().size() != static_cast<size_t>(sz) * sz * 3) return {ErrorCode::kCorruptData, path + ": bad raw image size"};
        s.rgb = cv::Mat(sz, sz, CV_8UC3, const_cast<char*>(ps.image().data())).clone();
      }
      if (ps.action_size() != 7 || ps.chunk_size() != 7 * p.horizon()) {
        return {ErrorCode::kCorruptData, path + ": record " + std::to_string(record) + ": action/chunk size"};
      }
      for (int i = 0; i < 7; ++i) s.action[i] = ps.action(i);
      s.chunk.resize(static_cast<size_t>(p.horizon()));
      for (int k = 0; k < p.horizon(); ++k) for (int i = 0; i < 7; ++i) s.chunk[k][i] = ps.chunk(7 * k + i);
      s.in_intro = ps.in_intro();
      s.after_success = ps.after_success();
      if (ps.state_size() != 0 && ps.state_size() != kStateDim) {
        return {ErrorCode::kCorruptData, path + ": record " + std::to_string(record) + ": state has " +
                                             std::to_string(ps.state_size()) + " values, not " + std::to_string(kStateDim)};
      }
      s.state.assign(ps.state().begin(), ps.state().end());
      if (ps.objects_size() % kSceneObjectDim != 0 || (ps.pixels_size() != 0 && ps.pixels_size() != kPixelsDim)) {
        return {ErrorCode::kCorruptData, path + ": record " + std::to_string(record) + ": objects/pixels size"};
      }
      s.objects.assign(ps.objects().begin(), ps.objects().end());
      s.pixels.assign(ps.pixels().begin(), ps.pixels().end());
      s.observation_state.assign(ps.observation_state().begin(), ps.observation_state().end());
      e.steps.push_back(std::move(s));
    }
    out->push_back(std::move(e));
  }
  return Status::Ok();
}

}  // namespace lamem::tabletop

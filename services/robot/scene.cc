#include "services/robot/scene.h"

#include <algorithm>
#include <cmath>
#include <random>

#include <opencv2/imgproc.hpp>

namespace lamem::robot {
namespace {

// Workspace: x, y in [-0.3, 0.3], z in [0, 0.4] metres.
constexpr float kHalfWidth = 0.3f;
constexpr float kMaxZ = 0.4f;

struct Colour {
  const char* name;
  cv::Scalar bgr;
};
constexpr int kNumColours = 6;
const Colour kColours[kNumColours] = {{"red", {40, 40, 220}},   {"green", {60, 180, 60}},
                                      {"blue", {200, 90, 40}},  {"yellow", {40, 210, 230}},
                                      {"purple", {160, 60, 150}}, {"orange", {30, 140, 240}}};

// Fixed oblique pinhole camera looking at the table from the front and above.
cv::Point2f Project(float x, float y, float z, int size) {
  const float cam_y = -0.75f, cam_z = 0.65f;  // camera at (0, -0.75, 0.65) looking at the origin
  const float pitch = std::atan2(cam_z, -cam_y);
  const float dy = y - cam_y, dz = z - cam_z;
  // Rotate into camera frame: forward along the line of sight.
  const float fwd = dy * std::cos(pitch) - dz * std::sin(pitch);
  const float up = dy * std::sin(pitch) + dz * std::cos(pitch);
  const float f = 1.3f * static_cast<float>(size);
  return {static_cast<float>(size) / 2 + f * x / fwd, static_cast<float>(size) / 2 - f * up / fwd};
}

}  // namespace

SyntheticScene::SyntheticScene(uint64_t seed, int num_blocks) {
  std::mt19937_64 rng(seed);
  std::uniform_real_distribution<float> pos(-0.2f, 0.2f);
  std::vector<int> colours(kNumColours);
  for (int i = 0; i < kNumColours; ++i) colours[i] = i;
  std::shuffle(colours.begin(), colours.end(), rng);
  for (int i = 0; i < std::min(num_blocks, kNumColours); ++i) {
    Block b;
    // Rejection-sample so blocks never overlap.
    for (int tries = 0; tries < 100; ++tries) {
      b.pos = {pos(rng), pos(rng), 0.f};
      bool clear = true;
      for (const auto& o : blocks_) clear &= std::hypot(o.pos[0] - b.pos[0], o.pos[1] - b.pos[1]) > 2.5f * kBlockSize;
      if (clear) break;
    }
    b.colour = kColours[colours[i]].bgr;
    b.name = kColours[colours[i]].name;
    blocks_.push_back(b);
  }
}

std::string SyntheticScene::Instruction() const {
  if (blocks_.size() < 2) return "pick up the " + blocks_.at(0).name + " block";
  return "put the " + blocks_[0].name + " block on the " + blocks_[1].name + " block";
}

bool SyntheticScene::Success() const {
  if (blocks_.size() < 2) return held_ == 0 && blocks_[0].pos[2] > kBlockSize;
  const auto& a = blocks_[0].pos;
  const auto& b = blocks_[1].pos;
  return held_ < 0 && std::fabs(a[0] - b[0]) < kBlockSize / 2 && std::fabs(a[1] - b[1]) < kBlockSize / 2 &&
         std::fabs(a[2] - (b[2] + kBlockSize)) < 1e-4f;
}

Status SyntheticScene::Apply(const float a[7]) {
  for (int i = 0; i < 7; ++i) {
    if (!std::isfinite(a[i])) {
      return {ErrorCode::kNonFinite, "action[" + std::to_string(i) + "]: not finite"};
    }
  }
  for (int i = 0; i < 3; ++i) gripper_[i] += std::clamp(a[i], -kMaxDelta, kMaxDelta);
  gripper_[0] = std::clamp(gripper_[0], -kHalfWidth, kHalfWidth);
  gripper_[1] = std::clamp(gripper_[1], -kHalfWidth, kHalfWidth);
  gripper_[2] = std::clamp(gripper_[2], 0.0f, kMaxZ);
  const bool want_open = a[6] > 0.5f;
  if (open_ && !want_open && held_ < 0) {
    for (size_t i = 0; i < blocks_.size(); ++i) {
      const auto& p = blocks_[i].pos;
      float d = std::hypot(p[0] - gripper_[0], p[1] - gripper_[1], p[2] + kBlockSize - gripper_[2]);
      if (d < kGraspRadius) {
        held_ = static_cast<int>(i);
        break;
      }
    }
  }
  if (!open_ && want_open && held_ >= 0) {
    // Release: the block drops onto the highest block beneath it, or the table.
    auto& b = blocks_[held_];
    float floor = 0.f;
    for (size_t i = 0; i < blocks_.size(); ++i) {
      if (static_cast<int>(i) == held_) continue;
      const auto& o = blocks_[i].pos;
      if (std::fabs(o[0] - b.pos[0]) < kBlockSize && std::fabs(o[1] - b.pos[1]) < kBlockSize) {
        floor = std::max(floor, o[2] + kBlockSize);
      }
    }
    b.pos[2] = floor;
    held_ = -1;
  }
  open_ = want_open;
  if (held_ >= 0) blocks_[held_].pos = {gripper_[0], gripper_[1], std::max(0.f, gripper_[2] - kBlockSize)};
  return Status::Ok();
}

std::vector<float> SyntheticScene::State() const {
  // Half the finger spacing: the tabletop's numbers, so a policy trained on
  // either reads the same widths (closed fingers stop at the held block).
  constexpr float kOpenHalf = 0.028f, kClosedHalf = 0.012f, kPadHalf = 0.004f;
  float half = open_ ? kOpenHalf : kClosedHalf;
  if (!open_ && held_ >= 0) half = std::clamp(kBlockSize / 2 + kPadHalf, kClosedHalf, kOpenHalf);
  return {gripper_[0], gripper_[1], gripper_[2], 2 * half};
}

cv::Mat SyntheticScene::Render(int size) const {
  cv::Mat img(size, size, CV_8UC3, cv::Scalar(235, 225, 215));  // wall
  // Table top as a projected quad.
  std::vector<cv::Point> table;
  for (auto [x, y] : {std::pair{-kHalfWidth, -kHalfWidth}, {kHalfWidth, -kHalfWidth}, {kHalfWidth, kHalfWidth},
                      {-kHalfWidth, kHalfWidth}}) {
    table.push_back(Project(x, y, 0.f, size));
  }
  cv::fillConvexPoly(img, table, cv::Scalar(120, 150, 185), cv::LINE_AA);
  // Far-to-near drawing order (painter's algorithm on y, then z).
  std::vector<int> order(blocks_.size());
  for (size_t i = 0; i < order.size(); ++i) order[i] = static_cast<int>(i);
  std::sort(order.begin(), order.end(), [&](int a, int b) {
    return blocks_[a].pos[1] != blocks_[b].pos[1] ? blocks_[a].pos[1] > blocks_[b].pos[1]
                                                  : blocks_[a].pos[2] < blocks_[b].pos[2];
  });
  const float h = kBlockSize / 2;
  for (int i : order) {
    const auto& b = blocks_[i];
    // Shadow on the table: darker ellipse, offset grows with height.
    cv::Point2f s = Project(b.pos[0] + 0.3f * b.pos[2], b.pos[1] + 0.3f * b.pos[2], 0.f, size);
    cv::ellipse(img, s, cv::Size(std::max(1, size / 28), std::max(1, size / 60)), 0, 0, 360,
                cv::Scalar(80, 100, 120), -1, cv::LINE_AA);
    std::vector<cv::Point> front, top;
    for (auto [x, z] : {std::pair{-h, 0.f}, {h, 0.f}, {h, kBlockSize}, {-h, kBlockSize}}) {
      front.push_back(Project(b.pos[0] + x, b.pos[1] - h, b.pos[2] + z, size));
    }
    for (auto [x, y] : {std::pair{-h, -h}, {h, -h}, {h, h}, {-h, h}}) {
      top.push_back(Project(b.pos[0] + x, b.pos[1] + y, b.pos[2] + kBlockSize, size));
    }
    cv::fillConvexPoly(img, front, b.colour * 0.75, cv::LINE_AA);  // shaded face
    cv::fillConvexPoly(img, top, b.colour, cv::LINE_AA);           // lit face
  }
  // Gripper: two fingers, gap shows open/closed, shadow shows height.
  cv::Point2f g = Project(gripper_[0], gripper_[1], gripper_[2], size);
  cv::Point2f gs = Project(gripper_[0], gripper_[1], 0.f, size);
  cv::circle(img, gs, std::max(1, size / 40), cv::Scalar(70, 90, 110), -1, cv::LINE_AA);
  const int gap = open_ ? size / 20 : size / 60;
  const int len = size / 14;
  cv::line(img, g + cv::Point2f(-gap, 0), g + cv::Point2f(-gap, static_cast<float>(len)), cv::Scalar(40, 40, 40),
           std::max(1, size / 80), cv::LINE_AA);
  cv::line(img, g + cv::Point2f(gap, 0), g + cv::Point2f(gap, static_cast<float>(len)), cv::Scalar(40, 40, 40),
           std::max(1, size / 80), cv::LINE_AA);
  cv::line(img, g + cv::Point2f(-gap, 0), g + cv::Point2f(gap, 0), cv::Scalar(40, 40, 40), std::max(1, size / 80),
           cv::LINE_AA);
  cv::Mat rgb;
  cv::cvtColor(img, rgb, cv::COLOR_BGR2RGB);
  return rgb;
}

}  // namespace lamem::robot

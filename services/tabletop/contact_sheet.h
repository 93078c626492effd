// ContactSheet: one episode as a grid of frames (every k-th query) with the
// executed actions drawn on: an arrow from the fingertip along the
// translation (x4 for visibility), a dot for the gripper command (green
// open, red closed), the step number; a header with task, instruction and
// outcome. Written as PNG with OpenCV. Not thread-safe.
#pragma once

#include <string>
#include <vector>

#include <opencv2/core.hpp>

#include "services/robot/ensembler.h"
#include "services/tabletop/world.h"

namespace lamem::tabletop {

class ContactSheet {
 public:
  ContactSheet(std::string title, int every = 4, int scale = 2) : title_(std::move(title)), every_(every), scale_(scale) {}
  // `world` is the state the frame shows (before the actions ran).
  void Add(int step, const cv::Mat& rgb, const World& world, const std::vector<robot::Action>& executed);
  // Writes the grid (BGR PNG); false on an I/O error.
  bool Write(const std::string& path, const std::string& outcome) const;
  size_t frames() const { return tiles_.size(); }

 private:
  std::string title_;
  int every_, scale_;
  std::vector<cv::Mat> tiles_;
};

}  // namespace lamem::tabletop

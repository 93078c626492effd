#include "services/tabletop/contact_sheet.h"

#include <cmath>

#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include "services/tabletop/renderer.h"

namespace lamem::tabletop {

void ContactSheet::Add(int step, const cv::Mat& rgb, const World& w, const std::vector<robot::Action>& executed) {
  if (step % every_ != 0) return;
  cv::Mat bgr, big;
  cv::cvtColor(rgb, bgr, cv::COLOR_RGB2BGR);
  cv::resize(bgr, big, cv::Size(), scale_, scale_, cv::INTER_NEAREST);
  const int size = big.cols;
  const Gripper& g = w.gripper;
  float x = g.x, y = g.y, z = g.z;
  cv::Point2f p0 = Project(x, y, z, size);
  for (const auto& a : executed) {
    const float nx = x + 4 * a[0], ny = y + 4 * a[1], nz = z + 4 * a[2];
    cv::Point2f p1 = Project(nx, ny, nz, size);
    cv::arrowedLine(big, p0, p1, cv::Scalar(0, 220, 255), 1, cv::LINE_AA, 0, 0.3);
    x = nx, y = ny, z = nz;
    p0 = p1;
  }
  if (!executed.empty()) {
    const bool open = executed.back()[6] > 0.5f;
    cv::circle(big, {size - 8, 8}, 5, open ? cv::Scalar(0, 200, 0) : cv::Scalar(0, 0, 230), -1, cv::LINE_AA);
  }
  cv::putText(big, std::to_string(step), {3, 12}, cv::FONT_HERSHEY_SIMPLEX, 0.38, cv::Scalar(255, 255, 255), 1,
              cv::LINE_AA);
  tiles_.push_back(big);
}

bool ContactSheet::Write(const std::string& path, const std::string& outcome) const {
  if (tiles_.empty()) return false;
  const int tile = tiles_[0].cols, cols = 8;
  const int rows = static_cast<int>((tiles_.size() + cols - 1) / cols);
  cv::Mat sheet(40 + rows * tile, cols * tile, CV_8UC3, cv::Scalar(30, 30, 30));
  cv::putText(sheet, title_, {6, 16}, cv::FONT_HERSHEY_SIMPLEX, 0.45, cv::Scalar(255, 255, 255), 1, cv::LINE_AA);
  cv::putText(sheet, outcome, {6, 34}, cv::FONT_HERSHEY_SIMPLEX, 0.45,
              outcome.rfind("success", 0) == 0 ? cv::Scalar(80, 220, 80) : cv::Scalar(80, 80, 240), 1, cv::LINE_AA);
  for (size_t i = 0; i < tiles_.size(); ++i) {
    const int r = static_cast<int>(i) / cols, c = static_cast<int>(i) % cols;
    tiles_[i].copyTo(sheet(cv::Rect(c * tile, 40 + r * tile, tile, tile)));
  }
  return cv::imwrite(path, sheet);
}

}  // namespace lamem::tabletop

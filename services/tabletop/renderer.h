// Renderer: draws a World from the fixed third-person camera with OpenCV:
// perspective projection, Lambert shading of every face from the scene's
// light, and cast shadows on the table (so height is visible). A pure
// function of the World: the same state gives the same pixels.
// Thread-safe (no shared state).
#pragma once

#include <opencv2/core.hpp>

#include "services/tabletop/world.h"

namespace lamem::tabletop {

// Pixel coordinates of world point (x, y, z) in a size x size image.
cv::Point2f Project(float x, float y, float z, int size);
// RGB8, size x size.
cv::Mat Render(const World& w, int size);
// As Render, but BGR (OpenCV's order, for writing files).
cv::Mat RenderBgr(const World& w, int size);

}  // namespace lamem::tabletop

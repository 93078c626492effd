// Image preparation for the vision encoder: validates a packed RGB uint8
// image and resizes it to the model's square input with OpenCV
// cv::resize(INTER_LINEAR) (chosen over Prismatic's PIL resize: available in
// C++, deterministic; the Python reference receives the already-resized
// image, so this choice never affects parity). Pure functions: thread-safe.
#pragma once

#include <cstdint>
#include <vector>

#include "common/nn/status.h"

namespace lamem::encoder {

constexpr int kMaxImageSide = 8192;

// rgb holds h*w*3 bytes, row-major HWC. out receives size*size*3 bytes.
nn::Status ResizeImage(const uint8_t* rgb, size_t nbytes, int h, int w, int size, std::vector<uint8_t>* out);

}  // namespace lamem::encoder

#include "services/encoder/image.h"

#include <cstring>

#include <opencv2/imgproc.hpp>

namespace lamem::encoder {

nn::Status ResizeImage(const uint8_t* rgb, size_t nbytes, int h, int w, int size, std::vector<uint8_t>* out) {
  if (h <= 0 || w <= 0 || h > kMaxImageSide || w > kMaxImageSide)
    return nn::InvalidArgumentError("image is " + std::to_string(h) + "x" + std::to_string(w) + ", sides must be 1.." +
                                    std::to_string(kMaxImageSide));
  if (nbytes != static_cast<size_t>(h) * w * 3)
    return nn::InvalidArgumentError("image has " + std::to_string(nbytes) + " bytes, expected h*w*3 = " +
                                    std::to_string(static_cast<size_t>(h) * w * 3));
  out->resize(static_cast<size_t>(size) * size * 3);
  if (h == size && w == size) {
    std::memcpy(out->data(), rgb, out->size());
    return nn::Status::Ok();
  }
  cv::Mat src(h, w, CV_8UC3, const_cast<uint8_t*>(rgb));
  cv::Mat dst(size, size, CV_8UC3, out->data());
  cv::resize(src, dst, cv::Size(size, size), 0, 0, cv::INTER_LINEAR);
  return nn::Status::Ok();
}

}  // namespace lamem::encoder

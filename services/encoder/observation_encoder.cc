#include "services/encoder/observation_encoder.h"

#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include "common/validate.h"

namespace lamem::encoder {

Status ObservationEncoder::Load(const weights::Checkpoint& ckpt) {
  config_ = ckpt.config;
  LAMEM_RETURN_IF_ERROR(encoder_.Load(*ckpt.weights, ckpt.config, ckpt.tokenizer_path));
  return state_.Load(*ckpt.weights, ckpt.config, ckpt.statistics_path);
}

Status ObservationEncoder::Warmup() {
  const int n = config_.image_size;
  std::vector<uint8_t> gray(static_cast<size_t>(n) * n * 3, 128);
  LAMEM_RETURN_IF_ERROR(encoder_.EncodeImage(gray.data(), gray.size(), n, n, &x_));
  LAMEM_RETURN_IF_ERROR(state_.Forward(state_.stats().mean, &s_));
  std::vector<int> ids;
  nn::Mat prompt;
  return encoder_.EncodeInstruction("warm up", &ids, &prompt);
}

Status ObservationEncoder::Encode(const msg::Observation& obs, EncodedViews* out) {
  LAMEM_RETURN_IF_ERROR(ValidateObservation(obs));
  // The state first: a robot reporting the wrong vector is told so before
  // any image work (s_t is [0 x C] when the checkpoint reads no state).
  LAMEM_RETURN_IF_ERROR(state_.Forward(obs.state, &s_));
  // Decode to packed RGB8.
  const uint8_t* rgb = obs.image.data();
  size_t nbytes = obs.image.size();
  int h = static_cast<int>(obs.height), w = static_cast<int>(obs.width);
  if (obs.image_format != static_cast<uint8_t>(msg::ImageFormat::kRawRgb8)) {
    cv::Mat buf(1, static_cast<int>(obs.image.size()), CV_8U, const_cast<uint8_t*>(obs.image.data()));
    cv::Mat bgr = cv::imdecode(buf, cv::IMREAD_COLOR);
    if (bgr.empty()) return {ErrorCode::kInvalidArgument, "image: PNG/JPEG payload does not decode"};
    // ValidateObservation bounded the header's dims before this decode; the
    // decoded image must be what the header said (the same limit holds).
    const ObservationLimits limits;
    if (static_cast<uint32_t>(bgr.cols) > limits.max_width || static_cast<uint32_t>(bgr.rows) > limits.max_height) {
      return {ErrorCode::kOutOfRange, "image: decoded " + std::to_string(bgr.cols) + "x" + std::to_string(bgr.rows) +
                                          " outside 1.." + std::to_string(limits.max_width) + "x" +
                                          std::to_string(limits.max_height)};
    }
    cv::Mat img;
    cv::cvtColor(bgr, img, cv::COLOR_BGR2RGB);
    decoded_.assign(img.data, img.data + img.total() * 3);
    rgb = decoded_.data();
    nbytes = decoded_.size();
    h = img.rows;
    w = img.cols;
  }
  LAMEM_RETURN_IF_ERROR(encoder_.EncodeImage(rgb, nbytes, h, w, &x_));
  Prompt& p = prompts_[obs.episode_id];
  if (p.embeddings.rows() == 0 || p.instruction != obs.instruction) {
    std::vector<int> ids;
    Status s = encoder_.EncodeInstruction(obs.instruction, &ids, &p.embeddings);
    if (!s.ok()) {
      prompts_.erase(obs.episode_id);
      return nn::WithContext(s, "instruction");
    }
    p.instruction = obs.instruction;
  }
  out->visual = &x_;
  out->instruction = &p.embeddings;
  out->state = &s_;
  return Status::Ok();
}

}  // namespace lamem::encoder

#include "services/encoder/encoder.h"

#include <cstring>

#include "common/nn/safetensors.h"
#include "services/encoder/image.h"

namespace lamem::encoder {

using nn::Mat;
using nn::Status;

Status Encoder::Load(const weights::SafeTensors& st, const ModelConfig& c, const std::string& tokenizer_path,
                     nn::GemmPrecision precision) {
  cfg_ = c;
  vits_.clear();
  vits_.resize(c.vision.size());
  feats_.resize(c.vision.size());
  for (size_t i = 0; i < c.vision.size(); ++i)
    LAMEM_RETURN_IF_ERROR(vits_[i].Load(st, "vision." + std::to_string(i), c.vision[i], c.image_size, precision));
  LAMEM_RETURN_IF_ERROR(proj_.Load(st, c, precision));
  LAMEM_RETURN_IF_ERROR(st.ReadMat("llm.embed_tokens.weight", {c.llm.vocab, c.llm.hidden}, &embed_));
  LAMEM_RETURN_IF_ERROR(tok_.Load(tokenizer_path, c.llm.max_instruction_tokens));
  if (tok_.vocab_size() > c.llm.vocab)
    return nn::InvalidArgumentError("tokenizer has " + std::to_string(tok_.vocab_size()) +
                                    " pieces, more than llm.vocab " + std::to_string(c.llm.vocab));
  return Status::Ok();
}

void Encoder::EncodeResized(const uint8_t* rgb, Mat* x_t) {
  const int N = cfg_.NumPatches();
  fused_.Resize(N, cfg_.VisionFeatureDim());
  int off = 0;
  for (size_t i = 0; i < vits_.size(); ++i) {
    vits_[i].Forward(rgb, &feats_[i]);
    const int W = vits_[i].width();
    for (int r = 0; r < N; ++r) std::memcpy(fused_.row(r) + off, feats_[i].row(r), sizeof(float) * W);
    off += W;
  }
  proj_.Forward(fused_, x_t);
}

Status Encoder::EncodeImage(const uint8_t* rgb, size_t nbytes, int h, int w, Mat* x_t) {
  LAMEM_RETURN_IF_ERROR(ResizeImage(rgb, nbytes, h, w, cfg_.image_size, &resized_));
  EncodeResized(resized_.data(), x_t);
  return Status::Ok();
}

Status Encoder::EncodeInstruction(const std::string& instruction, std::vector<int>* ids, Mat* prompt) {
  LAMEM_RETURN_IF_ERROR(tok_.Encode(instruction, ids));
  const int C = cfg_.llm.hidden;
  prompt->Resize(static_cast<int>(ids->size()), C);
  for (size_t i = 0; i < ids->size(); ++i) {
    const int id = (*ids)[i];
    if (id < 0 || id >= cfg_.llm.vocab) return nn::OutOfRangeError("token id " + std::to_string(id) + " outside vocab");
    std::memcpy(prompt->row(static_cast<int>(i)), embed_.row(id), sizeof(float) * C);
  }
  return Status::Ok();
}

}  // namespace lamem::encoder

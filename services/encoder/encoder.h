// lamem::encoder::Encoder: observation + instruction -> X_t and I
// (paper Sec. 3.3). Vision: resize (image.h) -> every ViT backbone ->
// channel concatenation (Prismatic DINOv2+SigLIP fusion) -> projector ->
// X_t [N_i x C]. Language: PromptTokenizer -> ids -> rows of the LLM's
// embedding table (llm.embed_tokens) -> I [n x C], BOS in row 0.
// Not thread-safe (owns scratch); one instance per serving thread.
#pragma once

#include <memory>
#include <string>
#include <vector>

#include "common/model/config.h"
#include "services/encoder/projector.h"
#include "services/encoder/tokenizer.h"
#include "services/encoder/vit.h"

namespace lamem::encoder {

class Encoder {
 public:
  // st holds vision.*, projector.* and llm.embed_tokens.weight.
  nn::Status Load(const weights::SafeTensors& st, const ModelConfig& c, const std::string& tokenizer_path,
                  nn::GemmPrecision precision = nn::GemmPrecision::kF32);
  // rgb: h x w x 3 uint8, any size (resized to image_size).
  nn::Status EncodeImage(const uint8_t* rgb, size_t nbytes, int h, int w, nn::Mat* x_t);
  // Already-resized image_size^2 x 3 image (parity tests, benchmarks).
  void EncodeResized(const uint8_t* rgb, nn::Mat* x_t);
  nn::Status EncodeInstruction(const std::string& instruction, std::vector<int>* ids, nn::Mat* prompt);
  const PromptTokenizer& tokenizer() const { return tok_; }
  // Per-backbone features of the last EncodeResized (tests).
  const nn::Mat& backbone_features(int i) const { return feats_[i]; }
  const nn::Mat& fused_features() const { return fused_; }

 private:
  ModelConfig cfg_;
  std::vector<ViT> vits_;
  Projector proj_;
  PromptTokenizer tok_;
  nn::Mat embed_;
  std::vector<nn::Mat> feats_;
  nn::Mat fused_;
  std::vector<uint8_t> resized_;
};

}  // namespace lamem::encoder

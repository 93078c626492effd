// lamem::encoder::Projector: Prismatic's fused-GELU MLP from the
// concatenated backbone features F to the LLM width C (X_t, paper Sec. 3.3):
// fc1 Linear(F,4F) - GELU - fc2 Linear(4F,C) - GELU - fc3 Linear(C,C).
// Keys projector.fc{1,2,3}.{weight,bias}. Not thread-safe (owns scratch).
#pragma once

#include "common/model/config.h"
#include "common/nn/linear.h"

namespace lamem::encoder {

class Projector {
 public:
  nn::Status Load(const weights::SafeTensors& st, const ModelConfig& c,
                  nn::GemmPrecision precision = nn::GemmPrecision::kF32);
  void Forward(const nn::Mat& features, nn::Mat* x_t);

 private:
  nn::Linear fc1_, fc2_, fc3_;
  nn::Mat h1_, h2_;
};

}  // namespace lamem::encoder

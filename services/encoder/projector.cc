#include "services/encoder/projector.h"

#include "common/nn/activations.h"

namespace lamem::encoder {

nn::Status Projector::Load(const weights::SafeTensors& st, const ModelConfig& c, nn::GemmPrecision precision) {
  const int F = c.VisionFeatureDim(), C = c.llm.hidden;
  LAMEM_RETURN_IF_ERROR(fc1_.Load(st, "projector.fc1", F, 4 * F, true, precision));
  LAMEM_RETURN_IF_ERROR(fc2_.Load(st, "projector.fc2", 4 * F, C, true, precision));
  return fc3_.Load(st, "projector.fc3", C, C, true, precision);
}

void Projector::Forward(const nn::Mat& f, nn::Mat* x) {
  fc1_.Forward(f, &h1_);
  nn::GeluErf(&h1_);
  fc2_.Forward(h1_, &h2_);
  nn::GeluErf(&h2_);
  fc3_.Forward(h2_, x);
}

}  // namespace lamem::encoder

// lamem-encoder: Observation -> EncodedObservation (X_t, I, s_t).
//   lamem-encoder --checkpoint DIR [--vendor fastdds|cyclone] [--domain N]
// Stateless apart from per-episode caches: several instances may run; each
// answers every observation (identical results, so duplicates are harmless).
#include "common/service/one_to_one.h"
#include "services/encoder/encoder_stage.h"

int main(int argc, char** argv) {
  using namespace lamem;
  return service::OneToOneMain<encoder::EncoderStage, msg::Observation, msg::EncodedObservation>(
      argc, argv, "lamem-encoder: vision encoder + instruction tokenizer as a service", "encoder", "lamem-encoder",
      topics::kObservation, topics::kEncodedObservation);
}

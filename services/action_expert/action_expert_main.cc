// lamem-action-expert: ActionTokens -> ActionChunk (DiT, DDIM).
//   lamem-action-expert --checkpoint DIR [--vendor ...]
// Stateless: several instances may run (identical results for one request).
#include "common/service/one_to_one.h"
#include "services/action_expert/action_expert_stage.h"

int main(int argc, char** argv) {
  using namespace lamem;
  return service::OneToOneMain<action_expert::ActionExpertStage, msg::ActionTokens, msg::ActionChunk>(
      argc, argv, "lamem-action-expert: diffusion action head as a service", "action_expert", "lamem-action-expert",
      topics::kActionTokens, topics::kActionChunk);
}

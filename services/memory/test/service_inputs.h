// MemoryService inputs made from the recorded fixture sequence: step t's
// EncodedObservation (X_t, I) and ActionTokens (H_action of step t), for the
// memory service's tests. Header only; no state beyond SequenceFixture's.
#pragma once

#include "common/messages.h"
#include "common/service/tensor_mat.h"
#include "services/memory/test/fixture_util.h"

namespace lamem::memory::testing {

class ServiceInputs : protected SequenceFixture {
 protected:
  msg::EncodedObservation EncodedOf(int64_t episode, int t) const {
    msg::EncodedObservation e;
    e.episode_id = episode;
    e.step = t;
    e.visual_tokens = service::MatToTensor(X(t));
    e.instruction_tokens = service::MatToTensor(instr_);
    return e;
  }
  msg::ActionTokens TokensOf(int64_t episode, int t) const {
    msg::ActionTokens a;
    a.episode_id = episode;
    a.step = t;
    a.action_tokens = service::MatToTensor(H(t));
    return a;
  }
};

}  // namespace lamem::memory::testing

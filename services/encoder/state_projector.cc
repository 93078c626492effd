#include "services/encoder/state_projector.h"

#include "common/nn/safetensors.h"

namespace lamem::encoder {

nn::Status StateProjector::Load(const weights::SafeTensors& st, const ModelConfig& c,
                                const std::string& statistics_path, nn::GemmPrecision precision) {
  hidden_ = c.llm.hidden;
  names_ = c.state.names;
  const int S = dim();
  if (S == 0) {
    // A projector the config does not declare is a mismatch between the
    // exporter and config.json, not something to ignore silently.
    for (const char* key : {"state_projector.weight", "state_projector.bias"})
      if (st.Has(key))
        return nn::InvalidArgumentError(st.path() + ": holds " + key + " but config.json declares no state");
    return nn::Status::Ok();
  }
  LAMEM_RETURN_IF_ERROR(nn::WithContext(proj_.Load(st, "state_projector", S, hidden_, true, precision),
                                        "config.json declares a state of " + std::to_string(S) + " values"));
  LAMEM_RETURN_IF_ERROR(LoadStateStats(statistics_path, "", S, &stats_));
  q_norm_.Resize(1, S);
  return nn::Status::Ok();
}

nn::Status StateProjector::Forward(const std::vector<float>& q, nn::Mat* s_t) {
  const int S = dim();
  if (S == 0) {
    s_t->Resize(0, hidden_);
    return nn::Status::Ok();
  }
  if (static_cast<int>(q.size()) != S) {
    std::string names;
    for (const auto& n : names_) names += (names.empty() ? "" : ", ") + n;
    return nn::InvalidArgumentError("observation.state: the checkpoint reads " + std::to_string(S) + " values [" +
                                    names + "], got " + std::to_string(q.size()));
  }
  for (int i = 0; i < S; ++i) q_norm_.at(0, i) = (q[i] - stats_.mean[i]) / stats_.std[i];
  proj_.Forward(q_norm_, s_t);
  return nn::Status::Ok();
}

}  // namespace lamem::encoder

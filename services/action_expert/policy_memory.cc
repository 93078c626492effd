#include "services/action_expert/policy_memory.h"

#include <cmath>
#include <string>

#include "common/nn/safetensors.h"

namespace lamem::action_expert {

using nn::Mat;
using nn::Status;

Status PolicyMemory::Load(const weights::SafeTensors& st, const ModelConfig& c, nn::GemmPrecision precision) {
  cfg_ = c;
  memory_ = MemoryConsumption::Create(c);
  short_slots_ = memory_->PolicyRows(false).max;
  const int H = c.action_expert.hidden;
  LAMEM_RETURN_IF_ERROR(embed_.Load(st, "policy_memory.embed", c.llm.hidden, H, true, precision));
  return st.ReadMat("policy_memory.pos", {memory_->PolicySlots(), H}, &pos_);
}

namespace {
Status CheckRows(const char* what, const Mat& m, const ConditioningRows& rows, int cols) {
  if (m.cols() != cols || !rows.Accepts(m.rows()))
    return nn::InvalidArgumentError(std::string("action expert: ") + what + " is [" + std::to_string(m.rows()) +
                                    " x " + std::to_string(m.cols()) + "], expected a multiple of " +
                                    std::to_string(rows.unit) + " rows in [" + std::to_string(rows.min) + ", " +
                                    std::to_string(rows.max) + "] x " + std::to_string(cols));
  for (size_t i = 0; i < m.size(); ++i)
    if (!std::isfinite(m.data()[i]))
      return Status(ErrorCode::kNonFinite, std::string("action expert: ") + what + " holds a non-finite value");
  return Status::Ok();
}
}  // namespace

Status PolicyMemory::Tokens(const Mat& short_rows, const Mat& long_rows, Mat* tokens) {
  const int C = cfg_.llm.hidden, H = cfg_.action_expert.hidden;
  LAMEM_RETURN_IF_ERROR(CheckRows("memory_short", short_rows, memory_->PolicyRows(false), C));
  LAMEM_RETURN_IF_ERROR(CheckRows("memory_long", long_rows, memory_->PolicyRows(true), C));
  const int ns = short_rows.rows(), nl = long_rows.rows();
  tokens->Resize(ns + nl, H);
  if (ns + nl == 0) return Status::Ok();
  // embed(cat(short, long)) + cat(pos[0:ns], pos[short_slots:short_slots+nl]), as ablations.py.
  rows_.Resize(ns + nl, C);
  if (ns) rows_.CopyRowsFrom(short_rows, 0, ns, 0);
  if (nl) rows_.CopyRowsFrom(long_rows, 0, nl, ns);
  embed_.Forward(rows_, tokens);
  for (int r = 0; r < ns + nl; ++r) {
    const float* p = pos_.row(r < ns ? r : short_slots_ + (r - ns));
    float* t = tokens->row(r);
    for (int i = 0; i < H; ++i) t[i] += p[i];
  }
  return Status::Ok();
}

}  // namespace lamem::action_expert

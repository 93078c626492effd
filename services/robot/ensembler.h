// ActionEnsembler: CogACT's adaptive action ensemble.
//
// The policy predicts a chunk of H actions at every query. The ensembler
// keeps the last K chunks; the action executed now averages every kept
// chunk's prediction for the current time, weighted by
//   w_i = exp(alpha * cos(a_now, a_i)),
// where a_now is the newest chunk's first action, so predictions that agree
// with the latest one count more (alpha = 0.1 as in CogACT).
// Not thread-safe.
#pragma once

#include <array>
#include <deque>
#include <vector>

namespace lamem::robot {

using Action = std::array<float, 7>;

class ActionEnsembler {
 public:
  ActionEnsembler(int max_chunks, float alpha) : max_chunks_(max_chunks), alpha_(alpha) {}
  // Adds the chunk predicted at this query (rows = horizon) and returns the
  // action to execute now.
  Action Step(const std::vector<Action>& chunk);
  void Reset() { history_.clear(); }

 private:
  struct Entry {
    std::vector<Action> chunk;
    int age = 0;  // queries since it was predicted
  };
  int max_chunks_;
  float alpha_;
  std::deque<Entry> history_;
};

}  // namespace lamem::robot

// sequence (memory: progress): press three coloured buttons in the stated
// order a, b, a, c. A pressed button looks exactly like an unpressed one, and
// the order revisits a: standing over a after pressing it, the frame cannot
// tell whether b (first visit) or c (second visit) comes next.
// Success: the four presses in order. Failure: any other press.
#include "services/tabletop/task.h"

namespace lamem::tabletop {
namespace {

class Sequence : public Task {
 public:
  std::unique_ptr<Task> Clone() const override { return std::make_unique<Sequence>(*this); }
  std::string name() const override { return "sequence"; }
  bool needs_memory() const override { return true; }
  int budget() const override { return 120; }

  bool Setup(Rng& layout, Rng& answer, World* w) override {
    auto colours = PickColours(layout, 3);
    for (int i = 0; i < 3; ++i) {
      Object b = MakeObject(Kind::kButton, colours[i].name, colours[i].bgr);
      if (!PlaceFree(*w, layout, 0.05f, &b)) return false;
      w->objects.push_back(b);
    }
    std::vector<std::string> used = {colours[0].name, colours[1].name, colours[2].name};
    AddDistractors(layout, layout.Int(3), used, w);
    order_ = {0, 1, 0, 2};
    Rng wording(answer.Next(), kWordingStream);
    instruction_ = Fill(Pick(wording, {"press {a}, {b}, {a}, then {c}", "push the buttons in order: {a}, {b}, {a}, {c}",
                                       "press the {a}, {b}, {a} and {c} buttons in order"}),
                        {{"a", colours[0].name}, {"b", colours[1].name}, {"c", colours[2].name}});
    return true;
  }

  Outcome Update(const World& w, const StepEvents& ev) override {
    for (int b : ev.pressed) {
      if (next_ >= order_.size() || b != order_[next_]) return Outcome::kFailure;
      ++next_;
    }
    return next_ == order_.size() ? Outcome::kSuccess : Outcome::kRunning;
  }

  Goal NextGoal(const World& w) const override {
    if (next_ >= order_.size()) return {Goal::kHome};
    return {Goal::kPress, order_[next_]};
  }

 private:
  std::vector<int> order_;
  size_t next_ = 0;
};

}  // namespace

std::unique_ptr<Task> NewSequence() { return std::make_unique<Sequence>(); }

}  // namespace lamem::tabletop

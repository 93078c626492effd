// stack (control, no memory): put the named block on top of the other named
// block. Success: the first rests on the second, released.
#include "services/tabletop/task.h"

namespace lamem::tabletop {
namespace {

class Stack : public Task {
 public:
  std::unique_ptr<Task> Clone() const override { return std::make_unique<Stack>(*this); }
  std::string name() const override { return "stack"; }
  bool needs_memory() const override { return false; }
  int budget() const override { return 90; }

  bool Setup(Rng& layout, Rng& answer, World* w) override {
    auto colours = PickColours(layout, 2);
    for (int i = 0; i < 2; ++i) {
      Object b = MakeObject(Kind::kBlock, colours[i].name, colours[i].bgr);
      if (!PlaceFree(*w, layout, 0.05f, &b)) return false;
      w->objects.push_back(b);
    }
    AddDistractors(layout, layout.Int(3), {colours[0].name, colours[1].name}, w);
    Rng wording(answer.Next(), kWordingStream);
    instruction_ = Fill(Pick(wording, {"stack the {a} block on the {b} block", "put the {a} block on top of the {b} block",
                                       "place the {a} block onto the {b} block"}),
                        {{"a", colours[0].name}, {"b", colours[1].name}});
    return true;
  }

  Outcome Update(const World& w, const StepEvents& ev) override {
    return RestsOn(w, 0, 1) ? Outcome::kSuccess : Outcome::kRunning;
  }

  Goal NextGoal(const World& w) const override {
    if (RestsOn(w, 0, 1)) return {Goal::kHome};
    if (w.gripper.held != 0) return {Goal::kPick, 0};
    return {Goal::kPlace, -1, w.objects[1].x, w.objects[1].y};
  }
};

}  // namespace

std::unique_ptr<Task> NewStack() { return std::make_unique<Stack>(); }

}  // namespace lamem::tabletop

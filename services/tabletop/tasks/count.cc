// count (memory: progress): press the named button exactly n times (n = 2..4,
// stated in the instruction), then move the gripper away. After each press
// the arm is back over the same unchanged button: the frame does not show
// how many presses were made. A second button is a distractor.
// Done when the fingertip leaves the button (8 cm) after at least one press:
// success iff presses == n. Failure at once on the (n+1)-th press or a press
// of the other button.
#include <cmath>

#include "services/tabletop/task.h"

namespace lamem::tabletop {
namespace {

constexpr float kLeave = 0.08f;

class Count : public Task {
 public:
  std::unique_ptr<Task> Clone() const override { return std::make_unique<Count>(*this); }
  std::string name() const override { return "count"; }
  bool needs_memory() const override { return true; }
  int budget() const override { return 110; }

  bool Setup(Rng& layout, Rng& answer, World* w) override {
    auto colours = PickColours(layout, 2);
    for (int i = 0; i < 2; ++i) {
      Object b = MakeObject(Kind::kButton, colours[i].name, colours[i].bgr);
      if (!PlaceFree(*w, layout, 0.08f, &b)) return false;
      w->objects.push_back(b);
    }
    AddDistractors(layout, layout.Int(3), {colours[0].name, colours[1].name}, w);
    n_ = 2 + layout.Int(3);
    static const char* kWords[] = {"zero", "one", "two", "three", "four"};
    Rng wording(answer.Next(), kWordingStream);
    instruction_ = Fill(Pick(wording, {"press the {c} button exactly {n} times", "push the {c} button {n} times",
                                       "press the {c} button {n} times, then move away"}),
                        {{"c", colours[0].name}, {"n", kWords[n_]}});
    return true;
  }

  Outcome Update(const World& w, const StepEvents& ev) override {
    for (int b : ev.pressed) {
      if (b != 0 || ++presses_ > n_) return Outcome::kFailure;
    }
    const Object& b = w.objects[0];
    if (presses_ > 0 && std::hypot(w.gripper.x - b.x, w.gripper.y - b.y) > kLeave) {
      return presses_ == n_ ? Outcome::kSuccess : Outcome::kFailure;
    }
    return Outcome::kRunning;
  }

  Goal NextGoal(const World& w) const override {
    if (presses_ < n_) return {Goal::kPress, 0};
    // Leave towards the table centre, 12 cm from the button.
    const Object& b = w.objects[0];
    float dx = 0.f - b.x, dy = 0.03f - b.y;
    const float d = std::hypot(dx, dy);
    if (d < 0.01f) dx = 1, dy = 0;
    const float k = 0.12f / std::max(d, 0.01f);
    return {Goal::kHome, -1, b.x + (d < 0.01f ? 0.12f : dx * k), b.y + (d < 0.01f ? 0.f : dy * k)};
  }

  int n() const { return n_; }

 private:
  int n_ = 2, presses_ = 0;
};

}  // namespace

std::unique_ptr<Task> NewCount() { return std::make_unique<Count>(); }

}  // namespace lamem::tabletop

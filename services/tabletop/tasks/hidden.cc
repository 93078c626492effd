// hidden (memory: what was seen): three identical cups stand upside down; in
// the intro one cup rises, the ball rolls under it and the cup comes down.
// From then on the cups look alike and the ball is invisible: lift the cup
// that hides it. The arm is frozen during the intro, so at the first step
// the policy controls, the frame is the same whichever cup hides the ball.
// Success: the right cup held and lifted 5 cm. Failure: another cup lifted
// 5 mm, before it would show what is under it (1 cm, kinematics rule 6):
// no peeking.
#include <cmath>

#include "services/tabletop/task.h"

namespace lamem::tabletop {
namespace {

constexpr int kRoll = 6, kIntro = 10;

class Hidden : public Task {
 public:
  std::unique_ptr<Task> Clone() const override { return std::make_unique<Hidden>(*this); }
  std::string name() const override { return "hidden"; }
  bool needs_memory() const override { return true; }
  int budget() const override { return 80; }
  int intro_steps() const override { return kIntro; }

  bool Setup(Rng& layout, Rng& answer, World* w) override {
    auto colours = PickColours(layout, 2);
    for (int i = 0; i < 3; ++i) {
      Object c = MakeObject(Kind::kCup, colours[0].name, colours[0].bgr);
      if (!PlaceFree(*w, layout, 0.06f, &c)) return false;
      w->objects.push_back(c);
    }
    Object ball = MakeObject(Kind::kBall, colours[1].name, colours[1].bgr);
    if (!PlaceFree(*w, layout, 0.04f, &ball)) return false;
    ball_ = static_cast<int>(w->objects.size());
    w->objects.push_back(ball);
    start_x_ = ball.x;
    start_y_ = ball.y;
    AddDistractors(layout, layout.Int(2), {colours[0].name, colours[1].name}, w);
    cup_ = answer.Int(3);
    Rng wording(layout.Next(), kWordingStream);
    instruction_ = Fill(Pick(wording, {"watch the {b} ball, then lift the cup that hides it",
                                       "lift the cup with the {b} ball under it",
                                       "find the {b} ball: pick up the cup it went under"}),
                        {{"b", colours[1].name}});
    return true;
  }

  // Steps 0..kRoll-1: the cup is up, the ball rolls under it; then the cup
  // comes down and covers the ball.
  void Intro(int step, World* w) override {
    Object& cup = w->objects[cup_];
    Object& ball = w->objects[ball_];
    const float f = std::min(1.f, static_cast<float>(step + 1) / kRoll);
    ball.x = start_x_ + f * (cup.x - start_x_);
    ball.y = start_y_ + f * (cup.y - start_y_);
    if (step < kRoll) {
      cup.z = 0.06f;
    } else {
      cup.z = std::max(0.f, 0.06f - 0.03f * static_cast<float>(step - kRoll + 1));
      if (cup.z == 0.f) {
        ball.visible = false;
        ball.covered_by = cup_;
      }
    }
  }

  Outcome Update(const World& w, const StepEvents& ev) override {
    const int held = w.gripper.held;
    if (held >= 0 && held < 3 && w.objects[held].z >= 0.005f) {
      if (held != cup_) return Outcome::kFailure;
      if (w.objects[held].z >= 0.05f) return Outcome::kSuccess;
    }
    return Outcome::kRunning;
  }

  Goal NextGoal(const World& w) const override { return {Goal::kLift, cup_}; }

  std::vector<int> look_alikes() const override { return {0, 1, 2}; }
  int answer() const override { return cup_; }

 private:
  int cup_ = 0, ball_ = 3;
  float start_x_ = 0, start_y_ = 0;
};

}  // namespace

std::unique_ptr<Task> NewHidden() { return std::make_unique<Hidden>(); }

}  // namespace lamem::tabletop

// cue (memory: a transient signal; this benchmark's own task): three
// identical bowls; during the intro a lamp lights one of them, then goes
// out. Put the named block in the bowl that was lit. The arm is frozen
// during the intro, so the first frame the policy controls is the same
// whichever bowl was lit.
// Success: the block rests in the lit bowl. Failure: it rests in another.
#include "services/tabletop/task.h"

namespace lamem::tabletop {
namespace {

constexpr int kLit = 4, kIntro = 6;

class Cue : public Task {
 public:
  std::unique_ptr<Task> Clone() const override { return std::make_unique<Cue>(*this); }
  std::string name() const override { return "cue"; }
  bool needs_memory() const override { return true; }
  int budget() const override { return 90; }
  int intro_steps() const override { return kIntro; }

  bool Setup(Rng& layout, Rng& answer, World* w) override {
    auto colours = PickColours(layout, 2);
    for (int i = 0; i < 3; ++i) {
      Object b = MakeObject(Kind::kBowl, colours[1].name, colours[1].bgr);
      if (!PlaceFree(*w, layout, 0.03f, &b)) return false;
      w->objects.push_back(b);
    }
    Object block = MakeObject(Kind::kBlock, colours[0].name, colours[0].bgr);
    if (!PlaceFree(*w, layout, 0.04f, &block)) return false;
    w->objects.push_back(block);
    AddDistractors(layout, layout.Int(2), {colours[0].name, colours[1].name}, w);
    bowl_ = answer.Int(3);
    Rng wording(layout.Next(), kWordingStream);
    instruction_ = Fill(Pick(wording, {"put the {b} block in the bowl that lit up", "a light marks one bowl: put the {b} block in it",
                                       "place the {b} block into the bowl the lamp showed"}),
                        {{"b", colours[0].name}});
    return true;
  }

  void Intro(int step, World* w) override { w->objects[bowl_].lit = step < kLit; }

  Outcome Update(const World& w, const StepEvents& ev) override {
    for (int i = 0; i < 3; ++i) {
      if (RestsOn(w, kBlock, i)) return i == bowl_ ? Outcome::kSuccess : Outcome::kFailure;
    }
    return Outcome::kRunning;
  }

  Goal NextGoal(const World& w) const override {
    if (w.gripper.held != kBlock) return {Goal::kPick, kBlock};
    return {Goal::kPlace, -1, w.objects[bowl_].x, w.objects[bowl_].y};
  }

  std::vector<int> look_alikes() const override { return {0, 1, 2}; }
  int answer() const override { return bowl_; }
  // Picking the block up needs no memory; which bowl it goes to does.
  bool DecisionAhead(const World& w) const override { return w.gripper.held == kBlock; }

 private:
  static constexpr int kBlock = 3;
  int bowl_ = 0;
};

}  // namespace

std::unique_ptr<Task> NewCue() { return std::make_unique<Cue>(); }

}  // namespace lamem::tabletop

// pick_place (control, no memory): put the named block in the named bowl or
// on the named plate. Success: the block rests on the receptacle, released.
// Everything needed is visible in every frame.
#include "services/tabletop/task.h"

namespace lamem::tabletop {
namespace {

class PickPlace : public Task {
 public:
  std::unique_ptr<Task> Clone() const override { return std::make_unique<PickPlace>(*this); }
  std::string name() const override { return "pick_place"; }
  bool needs_memory() const override { return false; }
  int budget() const override { return 90; }

  bool Setup(Rng& layout, Rng& answer, World* w) override {
    auto colours = PickColours(layout, 2);
    const Kind rk = layout.Int(2) ? Kind::kBowl : Kind::kPlate;
    Object r = MakeObject(rk, colours[1].name, colours[1].bgr);
    Object b = MakeObject(Kind::kBlock, colours[0].name, colours[0].bgr);
    if (!PlaceFree(*w, layout, 0.03f, &r)) return false;
    w->objects.push_back(r);
    if (!PlaceFree(*w, layout, 0.05f, &b)) return false;
    w->objects.push_back(b);
    AddDistractors(layout, layout.Int(3), {colours[0].name, colours[1].name}, w);
    receptacle_ = 0;
    block_ = 1;
    Rng wording(answer.Next(), kWordingStream);
    const std::string prep = rk == Kind::kBowl ? "in" : "on";
    instruction_ = Fill(Pick(wording, {"put the {b} block {p} the {r} {k}", "place the {b} block {p} the {r} {k}",
                                       "move the {b} block {p}to the {r} {k}"}),
                        {{"b", colours[0].name}, {"r", colours[1].name}, {"k", KindName(rk)},
                         {"p", prep == "in" ? "in" : "on"}});
    return true;
  }

  Outcome Update(const World& w, const StepEvents& ev) override {
    return RestsOn(w, block_, receptacle_) ? Outcome::kSuccess : Outcome::kRunning;
  }

  Goal NextGoal(const World& w) const override {
    if (RestsOn(w, block_, receptacle_)) return {Goal::kHome};
    if (w.gripper.held != block_) return {Goal::kPick, block_};
    return {Goal::kPlace, -1, w.objects[receptacle_].x, w.objects[receptacle_].y};
  }

 private:
  int receptacle_ = 0, block_ = 1;
};

}  // namespace

std::unique_ptr<Task> NewPickPlace() { return std::make_unique<PickPlace>(); }

}  // namespace lamem::tabletop

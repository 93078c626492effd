// restore (memory: where something was): put the named block on the plate,
// then put it back where it started. Nothing marks the start any more once
// the block has left it, so the policy must remember the place.
// Success: after the block rested on the plate, it is released on the table
// with its centre within kTolerance of its start. Failure: released on the
// table (not on the plate) farther away after the plate phase.
// The start is drawn from the answer stream, after every other object.
#include <cmath>

#include "services/tabletop/task.h"

namespace lamem::tabletop {
namespace {

constexpr float kTolerance = 0.03f;

class Restore : public Task {
 public:
  std::unique_ptr<Task> Clone() const override { return std::make_unique<Restore>(*this); }
  std::string name() const override { return "restore"; }
  bool needs_memory() const override { return true; }
  int budget() const override { return 160; }

  bool Setup(Rng& layout, Rng& answer, World* w) override {
    auto colours = PickColours(layout, 2);
    Object plate = MakeObject(Kind::kPlate, colours[1].name, colours[1].bgr);
    if (!PlaceFree(*w, layout, 0.03f, &plate)) return false;
    w->objects.push_back(plate);
    AddDistractors(layout, layout.Int(3), {colours[0].name, colours[1].name}, w);
    Object b = MakeObject(Kind::kBlock, colours[0].name, colours[0].bgr);
    if (!PlaceFree(*w, answer, 0.05f, &b)) return false;
    block_ = static_cast<int>(w->objects.size());
    w->objects.push_back(b);
    start_x_ = b.x;
    start_y_ = b.y;
    Rng wording(layout.Next(), kWordingStream);
    instruction_ = Fill(Pick(wording, {"put the {b} block on the {p} plate, then put it back",
                                       "move the {b} block to the {p} plate, then return it",
                                       "place the {b} block on the {p} plate, then back where it was"}),
                        {{"b", colours[0].name}, {"p", colours[1].name}});
    return true;
  }

  Outcome Update(const World& w, const StepEvents& ev) override {
    if (!visited_plate_) {
      visited_plate_ = RestsOn(w, block_, 0);
      return Outcome::kRunning;
    }
    if (ev.released == block_) {
      const Object& b = w.objects[block_];
      if (SupportUnder(w, b.x, b.y, block_) == 0) return Outcome::kRunning;  // back on the plate: try again
      if (b.z == 0.f && std::hypot(b.x - start_x_, b.y - start_y_) <= kTolerance) return Outcome::kSuccess;
      return Outcome::kFailure;
    }
    return Outcome::kRunning;
  }

  Goal NextGoal(const World& w) const override {
    const bool on_plate = RestsOn(w, block_, 0);
    if (!visited_plate_ && !on_plate) {
      if (w.gripper.held != block_) return {Goal::kPick, block_};
      return {Goal::kPlace, -1, w.objects[0].x, w.objects[0].y};
    }
    if (w.gripper.held != block_) {
      const Object& b = w.objects[block_];
      if (!on_plate && std::hypot(b.x - start_x_, b.y - start_y_) <= kTolerance) return {Goal::kHome};
      return {Goal::kPick, block_};
    }
    return {Goal::kPlace, -1, start_x_, start_y_};
  }

  // The way to the plate is in the instruction; the way back is memory.
  bool DecisionAhead(const World& w) const override { return visited_plate_ && w.gripper.held == block_; }

  float start_x() const { return start_x_; }
  float start_y() const { return start_y_; }

 private:
  int block_ = -1;
  float start_x_ = 0, start_y_ = 0;
  bool visited_plate_ = false;
};

}  // namespace

std::unique_ptr<Task> NewRestore() { return std::make_unique<Restore>(); }

}  // namespace lamem::tabletop

// Task: one benchmark task on the tabletop: it builds the seeded layout,
// words the instruction, plays its intro (tasks that show something first),
// turns each step's events into progress and a final outcome, and names the
// scripted expert's next subgoal from the true state (it may use what the
// task knows but the frame does not show: that is the expert's privilege).
//
// Seeds: the layout comes from Rng(seed, kLayoutStream) and the hidden answer
// (which cup, which bowl, where the block started) from Rng(answer_seed,
// kAnswerStream), so tests can change the answer with everything else equal.
// Value type behind Clone(); not thread-safe.
#pragma once

#include <memory>
#include <string>
#include <vector>

#include "services/tabletop/kinematics.h"
#include "services/tabletop/world.h"

namespace lamem::tabletop {

enum class Outcome { kRunning, kSuccess, kFailure };

// A subgoal of the scripted expert (services/tabletop/expert.h runs it).
struct Goal {
  enum Type { kWait, kPick, kPlace, kPress, kLift, kHome } type = kWait;
  int object = -1;    // kPick, kPress, kLift
  float x = 0, y = -0.18f;  // kPlace: where; kHome: where to wait (default the home pose)
};

class Task {
 public:
  virtual ~Task() = default;
  virtual std::unique_ptr<Task> Clone() const = 0;
  virtual std::string name() const = 0;
  virtual bool needs_memory() const = 0;
  virtual int budget() const = 0;  // actions per episode
  virtual int intro_steps() const { return 0; }
  // Builds the world and instruction; false if the layout could not be placed.
  virtual bool Setup(Rng& layout, Rng& answer, World* w) = 0;
  // Animates step `step` (< intro_steps()) of the intro; the arm is frozen.
  virtual void Intro(int step, World* w) {}
  // After each executed action (outside the intro).
  virtual Outcome Update(const World& w, const StepEvents& ev) = 0;
  virtual Goal NextGoal(const World& w) const = 0;

  // The memory decision, for the evaluator's decision readout and handoff
  // (progress.h, expert_policy.h): the look-alike objects that only the
  // memory tells apart and the index of the one the task wants (empty / -1
  // where the decision is not between objects).
  virtual std::vector<int> look_alikes() const { return {}; }
  virtual int answer() const { return -1; }
  // True once what is left of the episode turns on the memory decision
  // (asked outside the intro only). By default that is from the first step
  // the policy controls; cue and restore hold their decision until the
  // object is in the hand and only where it goes is left.
  virtual bool DecisionAhead(const World& w) const { return true; }

  const std::string& instruction() const { return instruction_; }

 protected:
  std::string instruction_;
};

constexpr uint64_t kLayoutStream = 1, kAnswerStream = 2, kWordingStream = 3;

// The registry: every task by name.
const std::vector<std::string>& TaskNames();
std::unique_ptr<Task> MakeTask(const std::string& name);  // nullptr if unknown

// Helpers shared by the task files.
// True when object `o` rests (not held) on support `s` (rule 5).
bool RestsOn(const World& w, int o, int s);
// Picks one of the templates by the wording stream.
std::string Pick(Rng& wording, const std::vector<std::string>& templates);
// Replaces every "{key}" in text.
std::string Fill(std::string text, const std::vector<std::pair<std::string, std::string>>& values);

// Each task file defines one of these.
std::unique_ptr<Task> NewPickPlace();
std::unique_ptr<Task> NewStack();
std::unique_ptr<Task> NewRestore();
std::unique_ptr<Task> NewSequence();
std::unique_ptr<Task> NewHidden();
std::unique_ptr<Task> NewCount();
std::unique_ptr<Task> NewCue();

}  // namespace lamem::tabletop

#include "services/tabletop/task.h"

#include <cmath>

namespace lamem::tabletop {

const std::vector<std::string>& TaskNames() {
  static const std::vector<std::string> names = {"pick_place", "stack", "restore", "sequence", "hidden", "count", "cue"};
  return names;
}

std::unique_ptr<Task> MakeTask(const std::string& name) {
  if (name == "pick_place") return NewPickPlace();
  if (name == "stack") return NewStack();
  if (name == "restore") return NewRestore();
  if (name == "sequence") return NewSequence();
  if (name == "hidden") return NewHidden();
  if (name == "count") return NewCount();
  if (name == "cue") return NewCue();
  return nullptr;
}

bool RestsOn(const World& w, int o, int s) {
  if (w.gripper.held == o) return false;
  const Object& a = w.objects[o];
  return SupportUnder(w, a.x, a.y, o) == s && std::fabs(a.z - w.objects[s].rest_height()) < 1e-4f;
}

std::string Pick(Rng& wording, const std::vector<std::string>& templates) {
  return templates[static_cast<size_t>(wording.Int(static_cast<int>(templates.size())))];
}

std::string Fill(std::string text, const std::vector<std::pair<std::string, std::string>>& values) {
  for (const auto& [k, v] : values) {
    const std::string key = "{" + k + "}";
    for (size_t p = text.find(key); p != std::string::npos; p = text.find(key, p + v.size())) {
      text.replace(p, key.size(), v);
    }
  }
  return text;
}

}  // namespace lamem::tabletop

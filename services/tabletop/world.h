// World: the true state of the tabletop (objects, gripper, lighting) and the
// layout helpers tasks use to build it. Units: metres; the table top is z = 0,
// x to the right, y away from the camera. Plain value type (copyable, so the
// expert can plan on a copy); not thread-safe.
#pragma once

#include <string>
#include <vector>

#include <opencv2/core.hpp>

#include "services/tabletop/rng.h"

namespace lamem::tabletop {

enum class Kind { kBlock, kBowl, kPlate, kCup, kButton, kBall };
const char* KindName(Kind k);

struct Object {
  Kind kind = Kind::kBlock;
  std::string colour;  // name used in instructions
  cv::Vec3f bgr;       // albedo in [0, 1]
  float x = 0, y = 0, z = 0;  // footprint centre; z = bottom
  float size = 0.04f;         // block edge, or diameter of the round objects
  float height = 0.04f;
  bool visible = true;        // false while covered (a ball under a cup)
  int covered_by = -1;        // the cup over this ball
  bool armed = true;          // buttons: the next descent registers a press
  int presses = 0;            // buttons: presses so far
  bool lit = false;           // bowls: the cue lamp is on

  float top() const { return z + height; }
  float radius() const { return 0.5f * size; }
  // Where an object released over this one comes to rest (its support height).
  float rest_height() const { return kind == Kind::kBowl ? z + 0.008f : top(); }
};

struct Gripper {
  float x = 0, y = -0.12f, z = 0.2f;  // fingertip centre
  bool open = true;
  int held = -1;                      // index into World::objects
  float hold_dx = 0, hold_dy = 0, hold_dz = 0;  // held object minus fingertip
};

struct Lighting {
  cv::Vec3f to_light{0.3f, -0.4f, 0.87f};  // unit vector towards the light
  float ambient = 0.5f, diffuse = 0.5f;
  cv::Vec3f table{0.55f, 0.65f, 0.75f}, wall{0.85f, 0.88f, 0.9f};  // BGR
};

struct World {
  std::vector<Object> objects;
  Gripper gripper;
  Lighting light;
  bool arm_frozen = false;  // during a task's intro the arm ignores actions
};

// Finger spacing of the parallel gripper (metres, between the finger
// centres): open 2 * 0.028, closed 2 * 0.012, closed on a held object
// 2 * clamp(held_radius + 0.004, 0.012, 0.028). Closed fingers stop at what
// they hold, as a real gripper's do. The one rule behind what the renderer
// draws and what the arm reports (TabletopEnv::State), so the two agree.
// held_radius: half the width of the held object, 0 when nothing is held.
float FingerSpacing(bool open, float held_radius);
// The same for the world's gripper and what it holds.
float FingerSpacing(const World& w);

// Sizes of each kind (metres): {size, height}.
Object MakeObject(Kind kind, const std::string& colour, cv::Vec3f bgr);

// The colour palette (names + BGR albedo), and a seeded jitter of the albedo.
struct Colour {
  const char* name;
  cv::Vec3f bgr;
};
const std::vector<Colour>& Palette();
// Picks n distinct palette colours in a seeded order, each albedo jittered.
std::vector<Colour> PickColours(Rng& rng, int n);

// Spawn region for objects (x in [-0.22, 0.22], y in [-0.14, 0.2]).
constexpr float kSpawnX = 0.22f, kSpawnYMin = -0.14f, kSpawnYMax = 0.2f;
// Samples a footprint centre for `o` at least `gap` clear of every object
// already in `w` (rejection sampling); false when no spot was found.
bool PlaceFree(const World& w, Rng& rng, float gap, Object* o);
// Seeded light, table and wall colours.
void RandomiseLighting(Rng& rng, World* w);
// Adds n distractor blocks in colours not in `used`.
void AddDistractors(Rng& rng, int n, const std::vector<std::string>& used, World* w);

}  // namespace lamem::tabletop

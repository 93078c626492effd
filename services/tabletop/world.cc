#include "services/tabletop/world.h"

#include <algorithm>
#include <cmath>

namespace lamem::tabletop {

const char* KindName(Kind k) {
  switch (k) {
    case Kind::kBlock: return "block";
    case Kind::kBowl: return "bowl";
    case Kind::kPlate: return "plate";
    case Kind::kCup: return "cup";
    case Kind::kButton: return "button";
    case Kind::kBall: return "ball";
  }
  return "?";
}

Object MakeObject(Kind kind, const std::string& colour, cv::Vec3f bgr) {
  Object o;
  o.kind = kind;
  o.colour = colour;
  o.bgr = bgr;
  switch (kind) {
    case Kind::kBlock: o.size = 0.04f; o.height = 0.04f; break;
    case Kind::kBowl: o.size = 0.11f; o.height = 0.035f; break;
    case Kind::kPlate: o.size = 0.12f; o.height = 0.012f; break;
    case Kind::kCup: o.size = 0.065f; o.height = 0.07f; break;
    case Kind::kButton: o.size = 0.05f; o.height = 0.015f; break;
    case Kind::kBall: o.size = 0.035f; o.height = 0.035f; break;
  }
  return o;
}

float FingerSpacing(bool open, float held_radius) {
  constexpr float kOpen = 0.028f, kClosed = 0.012f, kPadHalf = 0.004f;  // half spacings
  // Without the held-object stop a closed gripper looks the same whether it
  // holds the block beneath it or missed it, and the expert's labels for the
  // two (lift; re-open and retry) collide on one image.
  float half = open ? kOpen : kClosed;
  if (!open && held_radius > 0) half = std::clamp(held_radius + kPadHalf, kClosed, kOpen);
  return 2 * half;
}

float FingerSpacing(const World& w) {
  const int held = w.gripper.held;
  return FingerSpacing(w.gripper.open, held >= 0 ? w.objects[static_cast<size_t>(held)].radius() : 0.f);
}

const std::vector<Colour>& Palette() {
  static const std::vector<Colour> p = {
      {"red", {0.15f, 0.15f, 0.85f}},   {"green", {0.25f, 0.7f, 0.25f}},  {"blue", {0.8f, 0.35f, 0.15f}},
      {"yellow", {0.15f, 0.82f, 0.9f}}, {"purple", {0.6f, 0.2f, 0.55f}},  {"orange", {0.1f, 0.5f, 0.95f}},
      {"white", {0.92f, 0.92f, 0.92f}}, {"black", {0.12f, 0.12f, 0.12f}},
  };
  return p;
}

std::vector<Colour> PickColours(Rng& rng, int n) {
  std::vector<Colour> p = Palette();
  for (size_t i = p.size() - 1; i > 0; --i) std::swap(p[i], p[static_cast<size_t>(rng.Int(static_cast<int>(i) + 1))]);
  p.resize(std::min<size_t>(static_cast<size_t>(n), p.size()));
  for (auto& c : p) {
    for (int k = 0; k < 3; ++k) c.bgr[k] = std::clamp(c.bgr[k] + rng.Uniform(-0.06f, 0.06f), 0.f, 1.f);
  }
  return p;
}

bool PlaceFree(const World& w, Rng& rng, float gap, Object* o) {
  for (int tries = 0; tries < 200; ++tries) {
    const float x = rng.Uniform(-kSpawnX, kSpawnX), y = rng.Uniform(kSpawnYMin, kSpawnYMax);
    bool clear = true;
    for (const auto& other : w.objects) {
      clear &= std::hypot(other.x - x, other.y - y) > other.radius() + o->radius() + gap;
    }
    if (clear) {
      o->x = x;
      o->y = y;
      return true;
    }
  }
  return false;
}

void RandomiseLighting(Rng& rng, World* w) {
  const float az = rng.Uniform(-2.4f, -0.7f);  // light from the front-left to front-right
  const float el = rng.Uniform(0.75f, 1.2f);   // 43-69 degrees above the table
  w->light.to_light = {std::cos(el) * std::cos(az), std::cos(el) * std::sin(az), std::sin(el)};
  w->light.ambient = rng.Uniform(0.42f, 0.58f);
  w->light.diffuse = rng.Uniform(0.42f, 0.58f);
  const cv::Vec3f tables[3] = {{0.45f, 0.6f, 0.72f}, {0.6f, 0.62f, 0.6f}, {0.35f, 0.45f, 0.55f}};
  w->light.table = tables[rng.Int(3)];
  for (int k = 0; k < 3; ++k) {
    w->light.table[k] += rng.Uniform(-0.04f, 0.04f);
    w->light.wall[k] = rng.Uniform(0.8f, 0.92f);
  }
}

void AddDistractors(Rng& rng, int n, const std::vector<std::string>& used, World* w) {
  std::vector<Colour> free;
  for (const auto& c : PickColours(rng, static_cast<int>(Palette().size()))) {
    if (std::find(used.begin(), used.end(), c.name) == used.end()) free.push_back(c);
  }
  for (int i = 0; i < n && i < static_cast<int>(free.size()); ++i) {
    Object o = MakeObject(Kind::kBlock, free[i].name, free[i].bgr);
    if (PlaceFree(*w, rng, 0.03f, &o)) w->objects.push_back(o);
  }
}

}  // namespace lamem::tabletop

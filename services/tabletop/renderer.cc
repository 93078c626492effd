#include "services/tabletop/renderer.h"

#include <algorithm>
#include <array>
#include <cmath>

#include <opencv2/imgproc.hpp>

namespace lamem::tabletop {
namespace {

using V3 = cv::Vec3f;

// The camera: at kEye, looking at kTarget, z up (a fixed third-person view
// from the front and above, like a tabletop robot's shoulder camera).
const V3 kEye{0.f, -0.5f, 0.62f}, kTarget{0.f, 0.03f, 0.f};
constexpr float kFocal = 1.5f;  // focal length in image widths
constexpr int kSides = 14;       // polygon sides of round objects

struct Camera {
  V3 f, r, u;
  Camera() {
    f = cv::normalize(kTarget - kEye);
    r = cv::normalize(f.cross(V3{0, 0, 1}));
    u = r.cross(f);
  }
};
const Camera& Cam() {
  static const Camera c;
  return c;
}

float Depth(const V3& p) { return (p - kEye).dot(Cam().f); }

cv::Point2f Proj(const V3& p, int size) {
  const V3 d = p - kEye;
  const float z = std::max(1e-3f, d.dot(Cam().f));
  const float s = kFocal * static_cast<float>(size);
  return {0.5f * size + s * d.dot(Cam().r) / z, 0.5f * size - s * d.dot(Cam().u) / z};
}

// One drawable polygon: world corners, albedo, normal (for shading), depth.
struct Face {
  std::vector<V3> pts;
  V3 colour;
  V3 normal;
  float depth;
  bool emissive = false;
};

class Painter {
 public:
  Painter(const World& w, int size) : w_(w), size_(size) {}

  void Add(std::vector<V3> pts, V3 colour, V3 normal, bool emissive = false, float depth_bias = 0) {
    V3 c{0, 0, 0};
    for (const auto& p : pts) c += p;
    c *= 1.f / static_cast<float>(pts.size());
    // Back faces are never drawn.
    if (normal != V3{0, 0, 0} && normal.dot(kEye - c) <= 0) return;
    faces_.push_back({std::move(pts), colour, normal, Depth(c) + depth_bias, emissive});
  }
  void AddShadow(std::vector<V3> pts) { shadows_.push_back(std::move(pts)); }

  // A box with bottom centre (x, y, z).
  void Box(float x, float y, float z, float sx, float sy, float sz, V3 colour) {
    const float hx = sx / 2, hy = sy / 2;
    auto P = [&](float dx, float dy, float dz) { return V3{x + dx, y + dy, z + dz}; };
    Add({P(-hx, -hy, sz), P(hx, -hy, sz), P(hx, hy, sz), P(-hx, hy, sz)}, colour, {0, 0, 1});
    Add({P(-hx, -hy, 0), P(hx, -hy, 0), P(hx, -hy, sz), P(-hx, -hy, sz)}, colour, {0, -1, 0});
    Add({P(-hx, hy, 0), P(hx, hy, 0), P(hx, hy, sz), P(-hx, hy, sz)}, colour, {0, 1, 0});
    Add({P(hx, -hy, 0), P(hx, hy, 0), P(hx, hy, sz), P(hx, -hy, sz)}, colour, {1, 0, 0});
    Add({P(-hx, -hy, 0), P(-hx, hy, 0), P(-hx, hy, sz), P(-hx, -hy, sz)}, colour, {-1, 0, 0});
    Shadow({P(-hx, -hy, 0), P(hx, -hy, 0), P(hx, hy, 0), P(-hx, hy, 0), P(-hx, -hy, sz), P(hx, -hy, sz),
            P(hx, hy, sz), P(-hx, hy, sz)});
  }

  // A frustum (truncated cone) standing on (x, y, z): bottom radius r0, top r1.
  void Frustum(float x, float y, float z, float r0, float r1, float h, V3 colour, bool cap, V3 cap_colour,
               float bias = 0) {
    std::vector<V3> top, all;
    const float slope = (r0 - r1) / h;
    for (int i = 0; i < kSides; ++i) {
      const float a0 = 6.2831853f * i / kSides, a1 = 6.2831853f * (i + 1) / kSides;
      V3 b0{x + r0 * std::cos(a0), y + r0 * std::sin(a0), z}, b1{x + r0 * std::cos(a1), y + r0 * std::sin(a1), z};
      V3 t0{x + r1 * std::cos(a0), y + r1 * std::sin(a0), z + h}, t1{x + r1 * std::cos(a1), y + r1 * std::sin(a1), z + h};
      const float am = 0.5f * (a0 + a1);
      Add({b0, b1, t1, t0}, colour, cv::normalize(V3{std::cos(am), std::sin(am), slope}), false, bias);
      top.push_back(t0);
      all.push_back(b0);
      all.push_back(t0);
    }
    if (cap) Add(top, cap_colour, {0, 0, 1}, false, bias - 0.001f);
    Shadow(all);
  }

  // Ellipse-like flat disc at height z (no shadow), drawn after faces at depth.
  void Disc(float x, float y, float z, float r, V3 colour, float bias, bool emissive = false) {
    std::vector<V3> pts;
    for (int i = 0; i < kSides; ++i) {
      const float a = 6.2831853f * i / kSides;
      pts.push_back({x + r * std::cos(a), y + r * std::sin(a), z});
    }
    Add(pts, colour, {0, 0, 1}, emissive, bias);
  }

  // Shadow of a point set on the table: project along the light onto z = 0.
  void Shadow(const std::vector<V3>& pts) {
    const V3 L = w_.light.to_light;
    std::vector<V3> s;
    for (const auto& p : pts) s.push_back({p[0] - L[0] * p[2] / L[2], p[1] - L[1] * p[2] / L[2], 0.f});
    AddShadow(s);
  }

  void Draw(cv::Mat* img) {
    // Shadows: convex hull of each caster's projection, darkening the table.
    cv::Mat mask = cv::Mat::zeros(img->size(), CV_8U);
    for (const auto& s : shadows_) {
      std::vector<cv::Point2f> p2;
      for (const auto& p : s) p2.push_back(Proj(p, size_));
      std::vector<cv::Point2f> hull;
      cv::convexHull(p2, hull);
      std::vector<cv::Point> hi;
      for (const auto& p : hull) hi.push_back(cv::Point(cvRound(p.x * 16), cvRound(p.y * 16)));
      cv::fillConvexPoly(mask, hi, cv::Scalar(255), cv::LINE_AA, 4);
    }
    const float dark = 1.f - 0.6f * w_.light.diffuse;
    for (int yy = 0; yy < img->rows; ++yy) {
      const uint8_t* m = mask.ptr<uint8_t>(yy);
      cv::Vec3b* px = img->ptr<cv::Vec3b>(yy);
      for (int xx = 0; xx < img->cols; ++xx) {
        if (!m[xx]) continue;
        const float k = 1.f - (1.f - dark) * (m[xx] / 255.f);
        for (int c = 0; c < 3; ++c) px[xx][c] = static_cast<uint8_t>(px[xx][c] * k);
      }
    }
    // Faces far to near (painter's algorithm); stable for equal depths.
    std::stable_sort(faces_.begin(), faces_.end(), [](const Face& a, const Face& b) { return a.depth > b.depth; });
    const V3 L = w_.light.to_light;
    for (const auto& f : faces_) {
      const float shade = f.emissive ? 1.f : w_.light.ambient + w_.light.diffuse * std::max(0.f, f.normal.dot(L));
      cv::Scalar col(std::min(255.f, 255.f * f.colour[0] * shade), std::min(255.f, 255.f * f.colour[1] * shade),
                     std::min(255.f, 255.f * f.colour[2] * shade));
      std::vector<cv::Point> pts;
      for (const auto& p : f.pts) {
        cv::Point2f q = Proj(p, size_);
        pts.push_back(cv::Point(cvRound(q.x * 16), cvRound(q.y * 16)));
      }
      cv::fillConvexPoly(*img, pts, col, cv::LINE_AA, 4);
    }
  }

 private:
  const World& w_;
  int size_;
  std::vector<Face> faces_;
  std::vector<std::vector<V3>> shadows_;
};

void AddObject(const Object& o, Painter* p) {
  const V3 c = o.bgr;
  switch (o.kind) {
    case Kind::kBlock:
      p->Box(o.x, o.y, o.z, o.size, o.size, o.height, c);
      break;
    case Kind::kPlate:
      p->Frustum(o.x, o.y, o.z, o.radius() * 0.85f, o.radius(), o.height, c * 0.9f, true, c);
      break;
    case Kind::kBowl: {
      // Outer wall, then the rim opening and the inner floor seen through it.
      p->Frustum(o.x, o.y, o.z, o.radius() * 0.7f, o.radius(), o.height, c, false, c);
      p->Disc(o.x, o.y, o.top(), o.radius(), c * 0.55f, -0.002f);
      p->Disc(o.x, o.y + 0.01f, o.z + 0.008f + 0.02f, o.radius() * 0.6f, c * 0.8f, -0.004f);
      if (o.lit) p->Disc(o.x, o.y, o.top() + 0.002f, o.radius() * 0.8f, V3{0.6f, 1.f, 1.f}, -0.006f, true);
      break;
    }
    case Kind::kCup:  // upside down: wide at the bottom, closed top
      p->Frustum(o.x, o.y, o.z, o.radius(), o.radius() * 0.75f, o.height, c, true, c * 1.05f);
      break;
    case Kind::kButton:
      p->Frustum(o.x, o.y, o.z, o.radius(), o.radius(), 0.006f, V3{0.35f, 0.35f, 0.38f}, true, V3{0.3f, 0.3f, 0.32f});
      p->Frustum(o.x, o.y, o.z + 0.006f, o.radius() * 0.7f, o.radius() * 0.65f, o.height - 0.006f, c, true, c,
                 -0.003f);
      break;
    case Kind::kBall: {
      // A sphere as stacked frusta (shaded like one), radius r.
      const float r = o.radius();
      constexpr int kBands = 4;
      for (int i = 0; i < kBands; ++i) {
        const float a0 = -1.5708f + 3.14159f * i / kBands, a1 = -1.5708f + 3.14159f * (i + 1) / kBands;
        const float z0 = o.z + r + r * std::sin(a0), z1 = o.z + r + r * std::sin(a1);
        p->Frustum(o.x, o.y, z0, std::max(0.002f, r * std::cos(a0)), std::max(0.002f, r * std::cos(a1)), z1 - z0, c,
                   i == kBands - 1, c);
      }
      break;
    }
  }
}

// spacing: the finger spacing (world.h FingerSpacing, what the arm reports too).
void AddGripper(const Gripper& g, float spacing, Painter* p) {
  const V3 metal{0.3f, 0.3f, 0.33f}, pad{0.15f, 0.15f, 0.15f};
  const float gap = 0.5f * spacing;  // each finger's offset from the fingertip centre
  constexpr float kFinger = 0.045f, kPalm = 0.012f;
  p->Box(g.x - gap, g.y, g.z, 0.008f, 0.018f, kFinger, pad);
  p->Box(g.x + gap, g.y, g.z, 0.008f, 0.018f, kFinger, pad);
  p->Box(g.x, g.y, g.z + kFinger, 2 * gap + 0.012f, 0.022f, kPalm, metal);
  p->Box(g.x, g.y, g.z + kFinger + kPalm, 0.014f, 0.014f, 0.12f, metal);  // wrist / arm link
}

}  // namespace

cv::Point2f Project(float x, float y, float z, int size) { return Proj(V3{x, y, z}, size); }

cv::Mat RenderBgr(const World& w, int size) {
  const auto& L = w.light;
  cv::Scalar wall(255 * L.wall[0], 255 * L.wall[1], 255 * L.wall[2]);
  cv::Mat img(size, size, CV_8UC3, wall);
  // Table: a quad with a slight front-to-back shading gradient via two halves.
  std::vector<cv::Point> table;
  for (auto [x, y] : {std::pair{-0.45f, -0.45f}, {0.45f, -0.45f}, {0.45f, 0.4f}, {-0.45f, 0.4f}}) {
    cv::Point2f q = Proj(V3{x, y, 0.f}, size);
    table.push_back(cv::Point(cvRound(q.x * 16), cvRound(q.y * 16)));
  }
  const float tshade = L.ambient + L.diffuse * L.to_light[2];
  cv::fillConvexPoly(img, table,
                     cv::Scalar(std::min(255.f, 255 * L.table[0] * tshade), std::min(255.f, 255 * L.table[1] * tshade),
                                std::min(255.f, 255 * L.table[2] * tshade)),
                     cv::LINE_AA, 4);
  Painter painter(w, size);
  for (const auto& o : w.objects) {
    if (o.visible) AddObject(o, &painter);
  }
  AddGripper(w.gripper, FingerSpacing(w), &painter);
  painter.Draw(&img);
  return img;
}

cv::Mat Render(const World& w, int size) {
  cv::Mat rgb;
  cv::cvtColor(RenderBgr(w, size), rgb, cv::COLOR_BGR2RGB);
  return rgb;
}

}  // namespace lamem::tabletop

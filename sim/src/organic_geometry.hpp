#pragma once
// Plane geometry for the organic layout: segments, polygons (area, inside test, clipping to the
// site) and oriented rectangles (buildings, parking lots) with their signed distance and
// overlap test.

#include <algorithm>
#include <array>
#include <cmath>
#include <limits>
#include <vector>

#include "generator_parts.hpp"

namespace sim::gen::organic {

inline constexpr float kInf = std::numeric_limits<float>::infinity();

inline Vector2f left_of(const Vector2f& u) { return {-u.y(), u.x()}; }

inline float polygon_area(const std::vector<Vector2f>& poly) {
  float a = 0.0f;
  for (std::size_t i = 0; i < poly.size(); ++i) {
    const Vector2f& p = poly[i];
    const Vector2f& q = poly[(i + 1) % poly.size()];
    a += p.x() * q.y() - q.x() * p.y();
  }
  return 0.5f * a;
}

inline bool inside_polygon(const std::vector<Vector2f>& poly, const Vector2f& p) {
  bool in = false;
  for (std::size_t i = 0, j = poly.size() - 1; i < poly.size(); j = i++) {
    const Vector2f& a = poly[i];
    const Vector2f& b = poly[j];
    if ((a.y() > p.y()) != (b.y() > p.y()) &&
        p.x() < (b.x() - a.x()) * (p.y() - a.y()) / (b.y() - a.y()) + a.x())
      in = !in;
  }
  return in;
}

// Sutherland–Hodgman against the square [0, size]².
inline std::vector<Vector2f> clip_to_square(std::vector<Vector2f> poly, float size) {
  for (int side = 0; side < 4; ++side) {
    auto value = [&](const Vector2f& p) {  // >= 0 inside
      switch (side) {
        case 0:
          return p.x();
        case 1:
          return size - p.x();
        case 2:
          return p.y();
        default:
          return size - p.y();
      }
    };
    std::vector<Vector2f> out;
    for (std::size_t i = 0; i < poly.size(); ++i) {
      const Vector2f& a = poly[i];
      const Vector2f& b = poly[(i + 1) % poly.size()];
      const float va = value(a), vb = value(b);
      if (va >= 0.0f) out.push_back(a);
      if ((va >= 0.0f) != (vb >= 0.0f)) out.push_back(a + (b - a) * (va / (va - vb)));
    }
    poly = std::move(out);
    if (poly.empty()) break;
  }
  return poly;
}

// An oriented rectangle: corner c0 and its two sides (c0 + s*u*len + t*v*wid, s, t in [0, 1]).
struct Rect {
  Vector2f origin, u, v;  // u, v unit, v = left of u
  float length = 0.0f, depth = 0.0f;
  std::array<Vector2f, 4> corners() const {
    return {origin, origin + u * length, origin + u * length + v * depth,
            origin + v * depth};  // counter-clockwise
  }
  Vector2f centre() const { return origin + 0.5f * (u * length + v * depth); }
  float sdf(const Vector2f& p) const {  // signed distance, negative inside
    const Vector2f q = p - centre();
    const Vector2f d(std::abs(q.dot(u)) - 0.5f * length, std::abs(q.dot(v)) - 0.5f * depth);
    return d.cwiseMax(0.0f).norm() + std::min(std::max(d.x(), d.y()), 0.0f);
  }
};

inline bool rects_overlap(const Rect& a, const Rect& b, float margin) {
  for (const Rect* r : {&a, &b}) {
    for (const Vector2f& axis : {r->u, r->v}) {
      float amin = kInf, amax = -kInf, bmin = kInf, bmax = -kInf;
      for (const Vector2f& c : a.corners()) {
        amin = std::min(amin, c.dot(axis));
        amax = std::max(amax, c.dot(axis));
      }
      for (const Vector2f& c : b.corners()) {
        bmin = std::min(bmin, c.dot(axis));
        bmax = std::max(bmax, c.dot(axis));
      }
      if (amax + margin <= bmin || bmax + margin <= amin) return false;
    }
  }
  return true;
}

}  // namespace sim::gen::organic

#pragma once
// Test helper for analytic LiDAR and camera scenes: a flat quad (two triangles a-b-c, a-c-d)
// of one class and instance, grey albedo, appended to a FlatScene.

#include <Eigen/Core>
#include <cstdint>

#include "sim/scene.hpp"

inline void add_quad(sim::FlatScene& s, const Eigen::Vector3f& a, const Eigen::Vector3f& b,
                     const Eigen::Vector3f& c, const Eigen::Vector3f& d, sim::SemanticClass cls,
                     std::uint16_t instance = 0) {
  const int base = static_cast<int>(s.vertices.size());
  s.vertices.insert(s.vertices.end(), {a, b, c, d});
  s.triangles.emplace_back(base, base + 1, base + 2);
  s.triangles.emplace_back(base, base + 2, base + 3);
  for (int k = 0; k < 2; ++k) {
    s.triangle_class.push_back(cls);
    s.triangle_instance.push_back(instance);
    s.triangle_albedo.emplace_back(0.5f, 0.5f, 0.5f);
  }
}

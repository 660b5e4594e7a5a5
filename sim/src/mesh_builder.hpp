#pragma once
// The scene generator's materials (several variants per class, so renderers get colour variety)
// and its mesh builder, which appends walls, boxes, cylinders and ellipsoids to one Mesh.

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <algorithm>
#include <array>
#include <cmath>
#include <cstdint>
#include <stdexcept>
#include <string>
#include <string_view>
#include <vector>

#include "generator_rng.hpp"
#include "sim/scene.hpp"
#include "ugvreg/constants.hpp"

namespace sim::gen {

using Eigen::Vector2f;
using Eigen::Vector3f;
using Box2 = Eigen::AlignedBox2f;
using ugvreg::kPiF;

// ---------------------------------------------------------------------------------------------
// Materials: several variants per class, so renderers get colour variety.

struct MaterialSpec {
  std::string_view name;
  float r, g, b;  // Kd
};
constexpr std::array<MaterialSpec, 34> kMaterials{{
    {"road_asphalt", 0.18f, 0.18f, 0.19f},
    {"road_worn", 0.30f, 0.29f, 0.28f},
    {"road_patched", 0.13f, 0.13f, 0.14f},
    {"sidewalk_paving", 0.55f, 0.53f, 0.50f},
    {"sidewalk_concrete", 0.66f, 0.65f, 0.62f},
    {"sidewalk_plaza", 0.62f, 0.50f, 0.40f},
    {"sidewalk_kerb", 0.72f, 0.72f, 0.70f},
    {"grass_lawn", 0.22f, 0.45f, 0.15f},
    {"grass_meadow", 0.35f, 0.50f, 0.20f},
    {"grass_dry", 0.48f, 0.50f, 0.26f},
    {"building_brick", 0.50f, 0.24f, 0.17f},
    {"building_concrete", 0.60f, 0.60f, 0.58f},
    {"building_plaster", 0.82f, 0.77f, 0.64f},
    {"building_glass", 0.22f, 0.30f, 0.36f},
    {"building_roof_tar", 0.16f, 0.16f, 0.17f},
    {"building_roof_gravel", 0.42f, 0.40f, 0.37f},
    {"building_roof_tile", 0.55f, 0.25f, 0.18f},
    {"tree_trunk_bark", 0.30f, 0.22f, 0.14f},
    {"tree_canopy_oak", 0.16f, 0.34f, 0.10f},
    {"tree_canopy_lime", 0.30f, 0.46f, 0.16f},
    {"tree_canopy_pine", 0.10f, 0.24f, 0.12f},
    {"shrub_boxwood", 0.14f, 0.36f, 0.12f},
    {"shrub_privet", 0.22f, 0.42f, 0.16f},
    {"vehicle_paint_red", 0.60f, 0.06f, 0.05f},
    {"vehicle_paint_blue", 0.08f, 0.16f, 0.50f},
    {"vehicle_paint_silver", 0.70f, 0.70f, 0.72f},
    {"vehicle_paint_black", 0.04f, 0.04f, 0.05f},
    {"vehicle_paint_white", 0.85f, 0.85f, 0.85f},
    {"vehicle_glass", 0.08f, 0.10f, 0.12f},
    {"vehicle_tyre", 0.03f, 0.03f, 0.03f},
    {"obstacle_container_rust", 0.45f, 0.20f, 0.10f},
    {"obstacle_container_blue", 0.10f, 0.25f, 0.45f},
    {"obstacle_container_green", 0.15f, 0.35f, 0.20f},
    {"road_marking_white", 0.85f, 0.85f, 0.82f},
}};

inline Material make_material(std::string_view name) {
  for (const MaterialSpec& spec : kMaterials) {
    if (spec.name == name) {
      Material m;
      m.name = std::string(name);
      m.semantic_class = class_from_material_name(name).value();
      m.albedo = Vector3f(spec.r, spec.g, spec.b);
      return m;
    }
  }
  throw std::logic_error("scene_generator: no material named " + std::string(name));
}

// ---------------------------------------------------------------------------------------------
// Mesh building: appends primitives to one Mesh. Triangles face outward (counter-clockwise seen
// from outside); convex primitives orient each triangle away from their centre.

class Builder {
 public:
  explicit Builder(Mesh& mesh) : mesh_(mesh) {}
  std::uint16_t material(std::string_view name) {
    return mesh_.material_index(make_material(name));
  }
  int vertex(const Vector3f& p) {
    mesh_.vertices.push_back(p);
    return static_cast<int>(mesh_.vertices.size()) - 1;
  }
  void tri(int a, int b, int c, std::uint16_t m) {
    mesh_.triangles.emplace_back(a, b, c);
    mesh_.triangle_material.push_back(m);
  }
  // Flips the triangle if its normal points against `outward`.
  void tri_facing(int a, int b, int c, const Vector3f& outward, std::uint16_t m) {
    const Vector3f& pa = mesh_.vertices[static_cast<std::size_t>(a)];
    const Vector3f n = (mesh_.vertices[static_cast<std::size_t>(b)] - pa)
                           .cross(mesh_.vertices[static_cast<std::size_t>(c)] - pa);
    if (n.dot(outward) < 0.0f) std::swap(b, c);
    tri(a, b, c, m);
  }
  void quad(int a, int b, int c, int d, std::uint16_t m) {  // a b c d counter-clockwise
    tri(a, b, c, m);
    tri(a, c, d, m);
  }
  void quad(const Vector3f& a, const Vector3f& b, const Vector3f& c, const Vector3f& d,
            std::uint16_t m) {
    quad(vertex(a), vertex(b), vertex(c), vertex(d), m);
  }
  // A vertical wall over the segment a -> b; its outside is to the right of a -> b.
  void wall(const Vector2f& a, const Vector2f& b, float z0, float z1, std::uint16_t m) {
    if (z1 <= z0) return;
    quad(Vector3f(a.x(), a.y(), z0), Vector3f(b.x(), b.y(), z0), Vector3f(b.x(), b.y(), z1),
         Vector3f(a.x(), a.y(), z1), m);
  }
  // A horizontal rectangle facing up (or down).
  void horizontal(const Box2& r, float z, bool up, std::uint16_t m) {
    const Vector3f p00(r.min().x(), r.min().y(), z), p10(r.max().x(), r.min().y(), z);
    const Vector3f p11(r.max().x(), r.max().y(), z), p01(r.min().x(), r.max().y(), z);
    if (up)
      quad(p00, p10, p11, p01, m);
    else
      quad(p00, p01, p11, p10, m);
  }
  void box(const Vector3f& lo, const Vector3f& hi, std::uint16_t m, bool with_bottom = true) {
    const Vector2f a(lo.x(), lo.y()), b(hi.x(), lo.y()), c(hi.x(), hi.y()), d(lo.x(), hi.y());
    wall(a, b, lo.z(), hi.z(), m);
    wall(b, c, lo.z(), hi.z(), m);
    wall(c, d, lo.z(), hi.z(), m);
    wall(d, a, lo.z(), hi.z(), m);
    horizontal(Box2(a, c), hi.z(), true, m);
    if (with_bottom) horizontal(Box2(a, c), lo.z(), false, m);
  }
  // A closed cylinder between centres c0 and c1.
  void cylinder(const Vector3f& c0, const Vector3f& c1, float r, int sides, std::uint16_t m,
                bool caps) {
    const Vector3f axis = (c1 - c0).normalized();
    const Vector3f u =
        (std::abs(axis.z()) < 0.9f ? axis.cross(Vector3f::UnitZ()) : axis.cross(Vector3f::UnitX()))
            .normalized();
    const Vector3f v = axis.cross(u);
    const Vector3f centre = 0.5f * (c0 + c1);
    const int base = static_cast<int>(mesh_.vertices.size());
    for (int k = 0; k < sides; ++k) {
      const float t = 2.0f * kPiF * static_cast<float>(k) / static_cast<float>(sides);
      const Vector3f offset = r * (std::cos(t) * u + std::sin(t) * v);
      vertex(c0 + offset);
      vertex(c1 + offset);
    }
    for (int k = 0; k < sides; ++k) {
      const int a0 = base + 2 * k, a1 = a0 + 1, b0 = base + 2 * ((k + 1) % sides), b1 = b0 + 1;
      const Vector3f out = mesh_.vertices[static_cast<std::size_t>(a0)] +
                           mesh_.vertices[static_cast<std::size_t>(b1)] - 2.0f * centre;
      tri_facing(a0, b0, b1, out, m);
      tri_facing(a0, b1, a1, out, m);
    }
    if (!caps) return;
    const int m0 = vertex(c0), m1 = vertex(c1);
    for (int k = 0; k < sides; ++k) {
      const int a = base + 2 * k, b = base + 2 * ((k + 1) % sides);
      tri_facing(m0, a, b, c0 - c1, m);
      tri_facing(m1, a + 1, b + 1, c1 - c0, m);
    }
  }
  // An ellipsoid (UV sphere) whose vertex radii are jittered by +-jitter (relative), flattened
  // where it would reach below floor_z.
  void ellipsoid(const Vector3f& c, const Vector3f& radii, int segments, int rings, float jitter,
                 float floor_z, Rng& rng, std::uint16_t m) {
    auto point = [&](float polar, float azimuth) {
      const float s = 1.0f + jitter * (2.0f * rng.uniform() - 1.0f);
      const Vector3f unit(std::sin(polar) * std::cos(azimuth), std::sin(polar) * std::sin(azimuth),
                          std::cos(polar));
      Vector3f p = c + s * radii.cwiseProduct(unit);
      p.z() = std::max(p.z(), floor_z);
      return vertex(p);
    };
    const int top = point(0.0f, 0.0f);
    std::vector<int> ring_start;
    for (int r = 1; r < rings; ++r) {
      ring_start.push_back(static_cast<int>(mesh_.vertices.size()));
      for (int k = 0; k < segments; ++k) {
        point(kPiF * static_cast<float>(r) / static_cast<float>(rings),
              2.0f * kPiF * static_cast<float>(k) / static_cast<float>(segments));
      }
    }
    const int bottom = point(kPiF, 0.0f);
    auto at = [&](int r, int k) {
      return ring_start[static_cast<std::size_t>(r)] + (k % segments);
    };
    auto out = [&](int a, int b, int d) {
      return mesh_.vertices[static_cast<std::size_t>(a)] +
             mesh_.vertices[static_cast<std::size_t>(b)] +
             mesh_.vertices[static_cast<std::size_t>(d)] - 3.0f * c;
    };
    const int last = rings - 2;
    for (int k = 0; k < segments; ++k) {
      tri_facing(top, at(0, k), at(0, k + 1), out(top, at(0, k), at(0, k + 1)), m);
      tri_facing(bottom, at(last, k), at(last, k + 1), out(bottom, at(last, k), at(last, k + 1)),
                 m);
      for (int r = 0; r < last; ++r) {
        tri_facing(at(r, k), at(r + 1, k), at(r + 1, k + 1),
                   out(at(r, k), at(r + 1, k), at(r + 1, k + 1)), m);
        tri_facing(at(r, k), at(r + 1, k + 1), at(r, k + 1),
                   out(at(r, k), at(r + 1, k + 1), at(r, k + 1)), m);
      }
    }
  }

 private:
  Mesh& mesh_;
};

}  // namespace sim::gen

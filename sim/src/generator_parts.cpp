// The parts both layouts share: trees and shrubs (their shapes and meshes), the vehicle and
// container prototypes.

#include "generator_parts.hpp"

#include <algorithm>
#include <array>
#include <cmath>
#include <string>
#include <string_view>

namespace sim::gen {

Tree make_tree(const SceneGeneratorConfig& cfg, const Vector2f& p, std::uint64_t index,
               float max_radius) {
  Rng rng(cfg.seed, kTreeShape, index);
  Tree t;
  t.p = p;
  t.kind = rng.below(3);
  t.trunk_height_m = rng.uniform(3.2f, 4.5f);
  t.trunk_radius_m = rng.uniform(0.15f, 0.3f);
  t.canopy_radius_m = std::min(max_radius, rng.uniform(2.0f, 3.5f));
  t.canopy_half_height_m = t.kind == 2 ? rng.uniform(3.0f, 4.5f) : rng.uniform(1.8f, 3.0f);
  return t;
}

void build_vegetation(Builder& mb, const SceneGeneratorConfig& cfg, const Terrain& terrain,
                      const std::vector<Tree>& trees, const std::vector<Shrub>& shrubs) {
  static constexpr std::array<std::string_view, 3> kCanopies{"tree_canopy_oak", "tree_canopy_lime",
                                                             "tree_canopy_pine"};
  static constexpr std::array<std::string_view, 2> kShrubs{"shrub_boxwood", "shrub_privet"};
  const std::uint16_t bark = mb.material("tree_trunk_bark");
  for (std::size_t k = 0; k < trees.size(); ++k) {
    const Tree& t = trees[k];
    const float z0 = cfg.kerb_height_m + terrain.height(t.p);
    const Vector3f base(t.p.x(), t.p.y(), z0);
    // The canopy's centre, high enough that its (jittered) bottom is >= 2.6 m above the ground.
    const float h = std::max(t.trunk_height_m + 0.8f * t.canopy_half_height_m,
                             2.6f + 1.07f * t.canopy_half_height_m);
    mb.cylinder(base, base + Vector3f(0.0f, 0.0f, h), t.trunk_radius_m, 8, bark,
                false);  // up to the centre
    Rng rng(cfg.seed, kTreeShape, 1000000 + k);
    const Vector3f centre = base + Vector3f(0.0f, 0.0f, h);
    mb.ellipsoid(centre, Vector3f(t.canopy_radius_m, t.canopy_radius_m, t.canopy_half_height_m),
                 cfg.canopy_segments, cfg.canopy_rings, 0.06f, z0, rng,
                 mb.material(kCanopies[static_cast<std::size_t>(t.kind)]));
  }
  for (std::size_t k = 0; k < shrubs.size(); ++k) {
    const Shrub& s = shrubs[k];
    const float z0 = cfg.kerb_height_m + terrain.height(s.p);
    Rng rng(cfg.seed, kShrub, 1000000 + k);
    const Vector3f centre(s.p.x(), s.p.y(), z0 + 0.8f * s.radii.z());
    mb.ellipsoid(centre, s.radii, 12, 7, 0.1f, z0 + 0.02f, rng,
                 mb.material(kShrubs[static_cast<std::size_t>(s.kind)]));
  }
}

// ---------------------------------------------------------------------------------------------
// Movable objects: vehicle and container prototypes in their own frame (x forward, y left,
// z up, origin on the ground under their centre), placed as SceneObjects.

namespace {

Mesh vehicle_mesh(bool van, std::string_view paint) {
  Mesh mesh;
  Builder mb(mesh);
  const std::uint16_t body = mb.material(paint), glass = mb.material("vehicle_glass"),
                      tyre = mb.material("vehicle_tyre");
  const float hl = van ? 2.65f : 2.2f, hw = van ? 1.0f : 0.9f, wheel_r = van ? 0.36f : 0.32f;
  const float wheel_x = van ? 1.8f : 1.35f;
  for (const float sx : {-1.0f, 1.0f}) {
    for (const float sy : {-1.0f, 1.0f}) {
      const Vector3f c(sx * wheel_x, sy * (hw - 0.12f), wheel_r);
      mb.cylinder(c - Vector3f(0.0f, 0.11f, 0.0f), c + Vector3f(0.0f, 0.11f, 0.0f), wheel_r, 12,
                  tyre, true);
    }
  }
  if (van) {
    mb.box(Vector3f(-hl, -hw, 0.3f), Vector3f(hl - 1.1f, hw, 2.3f), body);
    mb.box(Vector3f(hl - 1.1f, -hw, 0.3f), Vector3f(hl, hw, 1.2f), body);
    mb.box(Vector3f(hl - 1.1f, -hw + 0.05f, 1.2f), Vector3f(hl - 0.2f, hw - 0.05f, 1.95f), glass);
  } else {
    mb.box(Vector3f(-hl, -hw, 0.28f), Vector3f(hl, hw, 0.95f), body);
    mb.box(Vector3f(-1.2f, -hw + 0.08f, 0.95f), Vector3f(0.9f, hw - 0.08f, 1.42f), glass);
    mb.box(Vector3f(-1.15f, -hw + 0.1f, 1.42f), Vector3f(0.8f, hw - 0.1f, 1.48f), body);
  }
  return mesh;
}

// A 20-foot container standing on the kerb-level ground (its frame's origin is at z = 0).
Mesh container_mesh(std::string_view paint, float floor_z) {
  Mesh mesh;
  Builder mb(mesh);
  mb.box(Vector3f(-3.03f, -1.22f, floor_z), Vector3f(3.03f, 1.22f, floor_z + 2.59f),
         mb.material(paint), false);
  return mesh;
}

}  // namespace

void add_prototypes(const SceneGeneratorConfig& cfg, Scene& scene) {
  scene.object_meshes.emplace_back("car_red", vehicle_mesh(false, "vehicle_paint_red"));
  scene.object_meshes.emplace_back("car_blue", vehicle_mesh(false, "vehicle_paint_blue"));
  scene.object_meshes.emplace_back("car_silver", vehicle_mesh(false, "vehicle_paint_silver"));
  scene.object_meshes.emplace_back("car_black", vehicle_mesh(false, "vehicle_paint_black"));
  scene.object_meshes.emplace_back("van_white", vehicle_mesh(true, "vehicle_paint_white"));
  scene.object_meshes.emplace_back("container_rust",
                                   container_mesh("obstacle_container_rust", cfg.kerb_height_m));
  scene.object_meshes.emplace_back("container_blue",
                                   container_mesh("obstacle_container_blue", cfg.kerb_height_m));
  scene.object_meshes.emplace_back("container_green",
                                   container_mesh("obstacle_container_green", cfg.kerb_height_m));
}

std::string_view road_material(std::uint64_t seed, std::uint64_t segment) {
  Rng rng(seed, kRoadVariant, segment);
  return kRoadMaterials[static_cast<std::size_t>(rng.chance(0.5f) ? 0 : 1 + rng.below(2))];
}

void facade(Builder& mb, int style, float base_z, const Vector2f& p, const Vector2f& q, float z0,
            float z1) {
  const std::uint16_t wall = mb.material(kWallMaterials[static_cast<std::size_t>(style)]);
  if (style != 2) {
    mb.wall(p, q, z0, z1, wall);
    return;
  }
  const std::uint16_t glass = mb.material("building_glass");
  for (float s = base_z; s < z1; s += 3.0f) {
    mb.wall(p, q, std::max(z0, s), std::min(z1, s + 1.1f), wall);
    mb.wall(p, q, std::max(z0, s + 1.1f), std::min(z1, s + 3.0f), glass);
  }
}

Shrub draw_shrub(Rng& rng, const Box2& area) {
  const Vector2f p = uniform_point(rng, area);
  const float r = rng.uniform(0.6f, 1.3f);
  return Shrub{p, Vector3f(r, r * rng.uniform(0.7f, 1.3f), rng.uniform(0.5f, 1.0f)), rng.below(2)};
}

bool free_of_trees(const Vector2f& p, float r, const std::vector<Tree>& trees, float factor) {
  return std::none_of(trees.begin(), trees.end(), [&](const Tree& t) {
    return (t.p - p).norm() < factor * (r + t.canopy_radius_m);
  });
}

bool near_a_trunk(const Vector2f& p, float r, const std::vector<Tree>& trees) {
  return std::any_of(trees.begin(), trees.end(),
                     [&](const Tree& t) { return (t.p - p).norm() < r + 0.6f; });
}

bool clear_of_vegetation(const Vector2f& p, float r, const std::vector<Tree>& trees,
                         const std::vector<Shrub>& shrubs) {
  return std::none_of(
             trees.begin(), trees.end(),
             [&](const Tree& t) { return (t.p - p).norm() < r + t.canopy_radius_m + 0.3f; }) &&
         std::none_of(shrubs.begin(), shrubs.end(),
                      [&](const Shrub& s) { return (s.p - p).norm() < r + s.radii.x(); });
}

SceneObject vehicle(const SceneGeneratorConfig& cfg, std::uint64_t index, const Vector2f& p,
                    const Vector2f& dir, int& cars, int& vans, bool allow_van) {
  static constexpr std::array<std::string_view, 4> kCars{"car_red", "car_blue", "car_silver",
                                                         "car_black"};
  Rng type(cfg.seed, kVehicleType, index);
  const bool van = allow_van && type.chance(0.2f);
  SceneObject o;
  o.id = van ? "van_" + std::to_string(vans++) : "car_" + std::to_string(cars++);
  o.mesh = van ? "van_white" : std::string(kCars[static_cast<std::size_t>(type.below(4))]);
  o.position_m = p;
  o.yaw_rad = std::atan2(dir.y(), dir.x());
  return o;
}

SceneObject container(std::size_t index, int paint, const Vector2f& p, float yaw_rad) {
  SceneObject o;
  o.id = "container_" + std::to_string(index);
  o.mesh = std::string(kContainerMeshes[static_cast<std::size_t>(paint)]);
  o.position_m = p;
  o.yaw_rad = yaw_rad;
  return o;
}

}  // namespace sim::gen

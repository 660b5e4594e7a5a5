#pragma once
// Internal to the scene generator: what both layouts share. The grid layout is grid_*.cpp
// (grid_site.hpp), the organic one organic_*.cpp (organic_site.hpp); generate_scene
// (scene_generator.cpp) picks one. Random streams: generator_rng.hpp; materials and the mesh
// builder: mesh_builder.hpp; the parts below are defined in generator_parts.cpp.

#include <cmath>
#include <cstdint>
#include <vector>

#include "generator_rng.hpp"
#include "mesh_builder.hpp"
#include "sim/scene_generator.hpp"

namespace sim::gen {

inline float snap(float v, float step = 0.5f) { return std::round(v / step) * step; }

inline float distance_to_box(const Vector2f& p, const Box2& box) {
  const Vector2f q = p.cwiseMax(box.min()).cwiseMin(box.max());
  return (p - q).norm();
}

// ---------------------------------------------------------------------------------------------
// Shared parts (generator_parts.cpp)

struct Tree {
  Vector2f p;
  float trunk_height_m, trunk_radius_m, canopy_radius_m, canopy_half_height_m;
  int kind;  // canopy material
};

struct Shrub {
  Vector2f p;
  Vector3f radii;
  int kind;
};

Tree make_tree(const SceneGeneratorConfig& cfg, const Vector2f& p, std::uint64_t index,
               float max_radius);
// Trees and shrubs standing on the raised ground (kerb height above the terrain).
void build_vegetation(Builder& mb, const SceneGeneratorConfig& cfg, const Terrain& terrain,
                      const std::vector<Tree>& trees, const std::vector<Shrub>& shrubs);
// The vehicle and container prototypes (object frames, origin on the ground).
void add_prototypes(const SceneGeneratorConfig& cfg, Scene& scene);

// The two layouts, on the terrain generate_scene made for them.
GeneratedSite generate_grid(const SceneGeneratorConfig& cfg,
                            const Terrain& terrain);  // grid_site.cpp
GeneratedSite generate_organic(const SceneGeneratorConfig& cfg, const Terrain& terrain);

}  // namespace sim::gen

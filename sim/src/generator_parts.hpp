#pragma once
// Internal to the scene generator: what both layouts share. The grid layout is grid_*.cpp
// (grid_site.hpp), the organic one organic_*.cpp (organic_site.hpp); generate_scene
// (scene_generator.cpp) picks one. Random streams: generator_rng.hpp; materials and the mesh
// builder: mesh_builder.hpp; the parts below are defined in generator_parts.cpp.

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdint>
#include <string_view>
#include <utility>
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

// Distance from p to the segment a-b (to a when the segment is a point).
inline float segment_distance(const Vector2f& p, const Vector2f& a, const Vector2f& b) {
  const Vector2f d = b - a;
  const float len2 = d.squaredNorm();
  const float t = len2 > 0.0f ? std::clamp((p - a).dot(d) / len2, 0.0f, 1.0f) : 0.0f;
  return (p - (a + t * d)).norm();
}

// A uniform point in `box` (x drawn as the compiler orders the two draws, as it always has).
inline Vector2f uniform_point(Rng& rng, const Box2& box) {
  return Vector2f(rng.uniform(box.min().x(), box.max().x()),
                  rng.uniform(box.min().y(), box.max().y()));
}

// 0, 1, ..., n - 1 in a seeded order (Fisher-Yates from the back, one below() per swap).
inline std::vector<std::size_t> shuffled_indices(std::size_t n, Rng rng) {
  std::vector<std::size_t> order(n);
  for (std::size_t i = 0; i < order.size(); ++i) order[i] = i;
  for (std::size_t i = order.size(); i > 1; --i)
    std::swap(order[i - 1], order[static_cast<std::size_t>(rng.below(static_cast<int>(i)))]);
  return order;
}

// Material and mesh variants, drawn by index.
inline constexpr std::array<std::string_view, 3> kRoadMaterials{"road_asphalt", "road_worn",
                                                                "road_patched"};
inline constexpr std::array<std::string_view, 3> kGrassMaterials{"grass_lawn", "grass_meadow",
                                                                 "grass_dry"};
inline constexpr std::array<std::string_view, 3> kWallMaterials{
    "building_brick", "building_plaster", "building_concrete"};  // BuildingPlan::style
inline constexpr std::array<std::string_view, 3> kRoofMaterials{
    "building_roof_tar", "building_roof_gravel", "building_roof_tile"};
inline constexpr std::array<std::string_view, 3> kContainerMeshes{
    "container_rust", "container_blue", "container_green"};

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

// A street segment's asphalt: the first variant half the time, else one of the other two.
std::string_view road_material(std::uint64_t seed, std::uint64_t segment);
// The walls of a building of `style` (0 brick, 1 plaster, 2 concrete with glass bands) along
// p -> q between z0 and z1; the glass bands are per 3 m storey counted from base_z.
void facade(Builder& mb, int style, float base_z, const Vector2f& p, const Vector2f& q, float z0,
            float z1);
// A shrub at a uniform point of `area`, radii 0.6-1.3 m across.
Shrub draw_shrub(Rng& rng, const Box2& area);
// True where a canopy of radius r at p keeps factor x (r + their radius) from every tree.
bool free_of_trees(const Vector2f& p, float r, const std::vector<Tree>& trees, float factor);
// True where a shrub of radius r at p comes within 0.6 m of a trunk.
bool near_a_trunk(const Vector2f& p, float r, const std::vector<Tree>& trees);
// True where an object of radius r at p is clear of every canopy (by 0.3 m) and shrub.
bool clear_of_vegetation(const Vector2f& p, float r, const std::vector<Tree>& trees,
                         const std::vector<Shrub>& shrubs);
// A parked car (or, where allow_van, a van one time in five) of the kVehicleType stream's draw
// `index`, at p facing dir; ids car_<cars++> / van_<vans++>.
SceneObject vehicle(const SceneGeneratorConfig& cfg, std::uint64_t index, const Vector2f& p,
                    const Vector2f& dir, int& cars, int& vans, bool allow_van);
inline bool is_van(const SceneObject& o) { return o.mesh == "van_white"; }
// Container number `index` of paint `paint` (kContainerMeshes) at p.
SceneObject container(std::size_t index, int paint, const Vector2f& p, float yaw_rad);

// The two layouts, on the terrain generate_scene made for them.
GeneratedSite generate_grid(const SceneGeneratorConfig& cfg,
                            const Terrain& terrain);  // grid_site.cpp
GeneratedSite generate_organic(const SceneGeneratorConfig& cfg, const Terrain& terrain);

}  // namespace sim::gen

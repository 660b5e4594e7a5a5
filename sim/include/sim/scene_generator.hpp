#pragma once
// The procedural urban site: a jittered street grid with kerbed sidewalks, lawns, buildings
// (rectangles, L-shapes, courtyards, arcades), trees, shrubs, parked vehicles and containers.
// World frame: x east, y north, z up, road surface at z = 0, the site spans [0, size_m]².
// Parameters and the layout rules: docs/SCENES.md, "Generator".

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <cstdint>
#include <string>
#include <utility>
#include <vector>

#include "sim/scene.hpp"

namespace sim {

// The street centre-line graph: intersections and street ends as nodes, the straight road
// segments between them as undirected edges. Routes for the robot are planned on it.
struct StreetNetwork {
  std::vector<Eigen::Vector2f> nodes_m;     // world xy
  std::vector<std::pair<int, int>> edges;   // indices into nodes_m
  float road_width_m = 8.0f;                // kerb to kerb
};

// Distance from `p_world` (xy) to the nearest edge's centre line; +infinity without edges.
float distance_to_centre_line(const StreetNetwork& streets, const Eigen::Vector2f& p_world);
// True where `p_world` lies on a road surface: within road_width_m / 2 - margin_m of a centre line.
bool is_drivable(const StreetNetwork& streets, const Eigen::Vector2f& p_world, float margin_m = 0.0f);

struct SceneGeneratorConfig {
  std::uint64_t seed = 1;
  float size_m = 200.0f;             // the site is [0, size_m]²
  // Streets
  float road_width_m = 8.0f;         // kerb to kerb, two lanes
  float sidewalk_width_m = 3.0f;
  float kerb_height_m = 0.12f;       // everything off the road is raised by this
  float block_min_m = 40.0f;         // block size between road edges (sidewalks included)
  float block_max_m = 70.0f;
  // Blocks
  float park_fraction = 0.2f;        // blocks that are lawns with trees, no buildings
  float lawn_fraction = 0.6f;        // building blocks whose open ground is grass (else paved)
  // Buildings
  float building_min_height_m = 4.0f;
  float building_max_height_m = 25.0f;
  int num_arcades = 1;               // buildings whose street side is an arcade (>= 1 if any fits)
  float arcade_clear_height_m = 3.5f;
  // Vegetation
  float street_tree_spacing_m = 12.0f;   // along both sides of every street
  float lawn_tree_density_per_ha = 60.0f;  // on lawns (1 ha = 10,000 m²)
  float shrub_density_per_ha = 100.0f;     // on lawns
  int canopy_segments = 24;          // tessellation of a canopy ellipsoid (longitude)
  int canopy_rings = 16;             // (latitude)
  // Movable objects
  int num_vehicles = 40;             // parked at the road edges
  int num_containers = 4;            // on open ground inside blocks
  // Tessellation
  float ground_cell_m = 1.0f;        // largest ground tile edge

  bool IsValid(std::string* why) const;
};

// An arcade: a ground storey open on pillars under a full upper storey. A ray at 1 m height
// along passage_a_m -> passage_b_m meets nothing; a vertical ray inside area_m meets the roof.
struct Arcade {
  Eigen::AlignedBox2f area_m;     // the open ground storey, world xy
  Eigen::Vector2f passage_a_m{0.0f, 0.0f};  // ends of the passage's centre line, world xy
  Eigen::Vector2f passage_b_m{0.0f, 0.0f};
  float floor_z_m = 0.0f;         // the paving under it
  float clear_height_m = 0.0f;    // above floor_z_m
  float roof_z_m = 0.0f;          // the building's flat roof
};

struct GeneratedSite {
  Scene scene;
  StreetNetwork streets;
  std::vector<Arcade> arcades;
};

// Deterministic in config.seed (counter-based random numbers, no global state); thread-safe.
// Throws std::invalid_argument when !config.IsValid().
GeneratedSite generate_scene(const SceneGeneratorConfig& config = {});

}  // namespace sim

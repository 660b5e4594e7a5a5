#pragma once
// The procedural urban site: streets with kerbed sidewalks, lawns, buildings, trees, shrubs,
// parked vehicles and containers, on a terrain. Two layouts: `grid`, a jittered Manhattan grid
// (rectangles, L-shapes, courtyards, arcades), and `organic`, an irregular street network
// (curved and diagonal streets of several widths, T- and Y-junctions, cul-de-sacs) whose faces
// are the blocks, with parking lots, plazas, footpaths over lawns and buildings along the
// street edges. World frame: x east, y north, z up; the road surface is the terrain (z = 0 when
// flat); the site spans [0, size_m]². Parameters and the layout rules: docs/SCENES.md, "Generator".

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <cstdint>
#include <string>
#include <utility>
#include <vector>

#include "sim/scene.hpp"
#include "sim/terrain.hpp"

namespace sim {

// The street centre-line graph: intersections and street ends as nodes, the straight road
// segments between them as undirected edges. Routes for the robot are planned on it.
struct StreetNetwork {
  std::vector<Eigen::Vector2f> nodes_m;    // world xy
  std::vector<std::pair<int, int>> edges;  // indices into nodes_m
  float road_width_m = 8.0f;               // kerb to kerb, of every edge unless edge_width_m says
  std::vector<float> edge_width_m;         // empty, or one width per edge
  float width_of(std::size_t edge) const {
    return edge < edge_width_m.size() ? edge_width_m[edge] : road_width_m;
  }
};

// Distance from `p_world` (xy) to the nearest edge's centre line; +infinity without edges.
float distance_to_centre_line(const StreetNetwork& streets, const Eigen::Vector2f& p_world);
// True where `p_world` lies on a road surface: within an edge's width / 2 - margin_m of its centre
// line.
bool is_drivable(const StreetNetwork& streets, const Eigen::Vector2f& p_world,
                 float margin_m = 0.0f);

enum class SiteLayout { kGrid, kOrganic };

struct SceneGeneratorConfig {
  std::uint64_t seed = 1;
  float size_m = 200.0f;  // the site is [0, size_m]²
  SiteLayout layout = SiteLayout::kGrid;
  float max_grade = 0.0f;  // terrain relief: the steepest grade anywhere (0.1 = 10 %), 0 flat
  // Streets
  float road_width_m = 8.0f;  // kerb to kerb, two lanes
  float sidewalk_width_m = 3.0f;
  float kerb_height_m = 0.12f;  // everything off the road is raised by this
  float block_min_m = 40.0f;    // block size between road edges (sidewalks included)
  float block_max_m = 70.0f;
  // Organic layout only (docs/SCENES.md "Organic layout")
  float parking_fraction = 0.15f;  // blocks with a parking lot (painted bays, parked cars)
  float plaza_fraction = 0.1f;     // blocks that are paved plazas with trees
  int num_cul_de_sacs = 2;         // dead-end streets into blocks, with a turning circle
  // Blocks
  float park_fraction = 0.2f;  // blocks that are lawns with trees, no buildings
  float lawn_fraction = 0.6f;  // building blocks whose open ground is grass (else paved)
  // Buildings
  float building_min_height_m = 4.0f;
  float building_max_height_m = 25.0f;
  int num_arcades = 1;  // buildings whose street side is an arcade (>= 1 if any fits)
  float arcade_clear_height_m = 3.5f;
  // Vegetation
  float street_tree_spacing_m = 12.0f;     // along both sides of every street
  float lawn_tree_density_per_ha = 60.0f;  // on lawns (1 ha = 10,000 m²)
  float shrub_density_per_ha = 100.0f;     // on lawns
  int canopy_segments = 24;                // tessellation of a canopy ellipsoid (longitude)
  int canopy_rings = 16;                   // (latitude)
  // Movable objects
  int num_vehicles = 40;   // parked at the road edges
  int num_containers = 4;  // on open ground inside blocks
  // Tessellation
  float ground_cell_m = 1.0f;  // largest ground tile edge

  bool IsValid(std::string* why) const;
};

// An arcade: a ground storey open on pillars under a full upper storey. A ray at 1 m height
// along passage_a_m -> passage_b_m meets nothing; a vertical ray inside area_m meets the roof.
struct Arcade {
  Eigen::AlignedBox2f area_m;               // the open ground storey, world xy
  Eigen::Vector2f passage_a_m{0.0f, 0.0f};  // ends of the passage's centre line, world xy
  Eigen::Vector2f passage_b_m{0.0f, 0.0f};
  float floor_z_m = 0.0f;       // the paving under it
  float clear_height_m = 0.0f;  // above floor_z_m
  float roof_z_m = 0.0f;        // the building's flat roof
};

// A block of the organic layout: a face of the street network, clipped to the site.
struct SiteBlock {
  std::vector<Eigen::Vector2f> polygon_m;  // counter-clockwise, on the street centre lines
  enum class Kind { kBuilt, kPark, kPlaza, kParking } kind = Kind::kBuilt;
};

struct GeneratedSite {
  Scene scene;  // scene.terrain is the height field under it
  StreetNetwork streets;
  std::vector<Arcade> arcades;    // grid layout only
  std::vector<SiteBlock> blocks;  // organic layout only
};

// Deterministic in config.seed (counter-based random numbers, no global state); thread-safe.
// Throws ugvreg::ConfigError ("SceneGeneratorConfig: " and the broken rule) when
// !config.IsValid().
GeneratedSite generate_scene(const SceneGeneratorConfig& config = {});

}  // namespace sim

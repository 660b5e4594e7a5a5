// The generator's public side: the street network queries, the config's rules and
// generate_scene, which makes the terrain and hands the site to one of the two layouts
// (grid_site.cpp, organic_site.cpp).

#include "sim/scene_generator.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#include <string>

#include "generator_parts.hpp"
#include "ugvreg/check.hpp"

namespace sim {
namespace {

using gen::Vector2f;

bool check(bool ok, const char* message, std::string* why) {
  if (!ok && why != nullptr) *why = message;
  return ok;
}

}  // namespace

float distance_to_centre_line(const StreetNetwork& streets, const Eigen::Vector2f& p_world) {
  float best = std::numeric_limits<float>::infinity();
  for (const auto& [a, b] : streets.edges) {
    const Vector2f pa = streets.nodes_m[static_cast<std::size_t>(a)],
                   pb = streets.nodes_m[static_cast<std::size_t>(b)];
    best = std::min(best, gen::segment_distance(p_world, pa, pb));
  }
  return best;
}

bool is_drivable(const StreetNetwork& streets, const Eigen::Vector2f& p_world, float margin_m) {
  for (std::size_t k = 0; k < streets.edges.size(); ++k) {
    const auto [a, b] = streets.edges[k];
    const Vector2f pa = streets.nodes_m[static_cast<std::size_t>(a)],
                   pb = streets.nodes_m[static_cast<std::size_t>(b)];
    if (gen::segment_distance(p_world, pa, pb) <= 0.5f * streets.width_of(k) - margin_m)
      return true;
  }
  return false;
}

bool SceneGeneratorConfig::IsValid(std::string* why) const {
  auto in = [](float v, float lo, float hi) { return v >= lo && v <= hi; };  // false for NaN
  return check(in(size_m, 20.0f, 5000.0f), "size_m must be in [20, 5000]", why) &&
         check(in(road_width_m, 2.0f, 40.0f), "road_width_m must be in [2, 40]", why) &&
         check(in(sidewalk_width_m, 0.5f, 10.0f), "sidewalk_width_m must be in [0.5, 10]", why) &&
         check(in(kerb_height_m, 0.0f, 0.5f), "kerb_height_m must be in [0, 0.5]", why) &&
         check(in(block_min_m, 2.0f * sidewalk_width_m + 4.0f, 1000.0f),
               "block_min_m must be >= 2 sidewalks + 4 m", why) &&
         check(in(block_max_m, block_min_m, 1000.0f), "block_max_m must be in [block_min_m, 1000]",
               why) &&
         check(size_m >= block_min_m + road_width_m, "size_m must hold one block and one road",
               why) &&
         check(in(park_fraction, 0.0f, 1.0f) && in(lawn_fraction, 0.0f, 1.0f),
               "fractions must be in [0, 1]", why) &&
         check(in(building_min_height_m, 2.5f, 500.0f),
               "building_min_height_m must be in [2.5, 500]", why) &&
         check(in(building_max_height_m, building_min_height_m, 500.0f),
               "building_max_height_m must be >= the minimum", why) &&
         check(num_arcades >= 0 && num_arcades <= 1000, "num_arcades must be in [0, 1000]", why) &&
         check(in(arcade_clear_height_m, 2.0f, 10.0f), "arcade_clear_height_m must be in [2, 10]",
               why) &&
         check(in(street_tree_spacing_m, 4.0f, 1000.0f), "street_tree_spacing_m must be >= 4",
               why) &&
         check(
             in(lawn_tree_density_per_ha, 0.0f, 400.0f) && in(shrub_density_per_ha, 0.0f, 2000.0f),
             "densities must be in [0, 400] trees/ha and [0, 2000] shrubs/ha", why) &&
         check(canopy_segments >= 6 && canopy_segments <= 128 && canopy_rings >= 4 &&
                   canopy_rings <= 128,
               "canopy_segments must be in [6, 128] and canopy_rings in [4, 128]", why) &&
         check(num_vehicles >= 0 && num_vehicles <= 100000 && num_containers >= 0 &&
                   num_containers <= 10000,
               "num_vehicles / num_containers out of range", why) &&
         check(in(ground_cell_m, 0.1f, 50.0f) && size_m / ground_cell_m <= 4000.0f,
               "ground_cell_m must be in [0.1, 50] with at most 4000 cells per side", why) &&
         check(in(max_grade, 0.0f, 0.3f), "max_grade must be in [0, 0.3]", why) &&
         check(in(parking_fraction, 0.0f, 1.0f) && in(plaza_fraction, 0.0f, 1.0f),
               "fractions must be in [0, 1]", why) &&
         check(num_cul_de_sacs >= 0 && num_cul_de_sacs <= 1000,
               "num_cul_de_sacs must be in [0, 1000]", why) &&
         check(layout == SiteLayout::kGrid || (size_m <= 2000.0f && road_width_m >= 5.0f),
               "the organic layout needs size_m <= 2000 and road_width_m >= 5", why);
}

GeneratedSite generate_scene(const SceneGeneratorConfig& cfg) {
  ugvreg::validate(cfg, "SceneGeneratorConfig");
  const Terrain terrain = make_terrain(cfg.seed, cfg.max_grade, cfg.size_m);
  if (cfg.layout == SiteLayout::kOrganic) return gen::generate_organic(cfg, terrain);
  return gen::generate_grid(cfg, terrain);
}

}  // namespace sim

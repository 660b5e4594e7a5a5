// The grid layout's vegetation: trees along both sides of every street, trees and shrubs on the
// lawns, each clear of buildings and of each other.

#include <algorithm>
#include <cmath>

#include "grid_site.hpp"

namespace sim::gen::grid {

// Room for a canopy at p: the distance to the nearest building and to the site's edge.
float clearance(const Vector2f& p, const Buildings& bs) {
  float d = std::min(bs.size_m - p.maxCoeff(), p.minCoeff());
  for (const BuildingPlan& b : bs.plans) d = std::min(d, distance_to_box(p, b.box()));
  return d;
}

// Trees along both sides of every street, 1.2 m from the kerb, clear of intersections.
// `along` holds the streets' centre coordinates (x when centres_are_x), `across` the crossing
// streets.
void plan_street_trees(const SceneGeneratorConfig& cfg, const Axis& along, const Axis& across,
                       bool centres_are_x, const Buildings& bs, std::vector<Tree>& trees) {
  const float off = along.half_road + std::min(1.2f, 0.5f * cfg.sidewalk_width_m);
  for (std::size_t s = 0; s < along.centres.size(); ++s) {
    for (const float side : {-1.0f, 1.0f}) {
      Rng rng(cfg.seed, kStreetTree, (centres_are_x ? 0u : 1u << 16) + s * 2 + (side > 0 ? 1 : 0));
      for (float t = rng.uniform(0.3f, 1.0f) * cfg.street_tree_spacing_m; t < cfg.size_m - 1.5f;
           t += cfg.street_tree_spacing_m * rng.uniform(0.85f, 1.15f)) {
        const bool skip = rng.chance(0.15f);
        const bool near_crossing =
            std::any_of(across.centres.begin(), across.centres.end(), [&](float c) {
              return std::abs(t - c) < across.half_road + cfg.sidewalk_width_m + 1.5f;
            });
        if (skip || near_crossing || t < 1.5f) continue;
        const float c = along.centres[s] + side * off;
        const Vector2f p = centres_are_x ? Vector2f(c, t) : Vector2f(t, c);
        const float room = clearance(p, bs) - 0.3f;
        if (room < 1.5f) continue;
        trees.push_back(make_tree(cfg, p, trees.size(), room));
      }
    }
  }
}

void plan_lawn_vegetation(const SceneGeneratorConfig& cfg, const std::vector<Block>& blocks,
                          const Buildings& bs, std::vector<Tree>& trees,
                          std::vector<Shrub>& shrubs) {
  for (std::size_t k = 0; k < blocks.size(); ++k) {
    if (!blocks[k].lawn) continue;
    const Box2 area(blocks[k].interior.min() + Vector2f(1.5f, 1.5f),
                    blocks[k].interior.max() - Vector2f(1.5f, 1.5f));
    if (area.isEmpty()) continue;
    const float ha = area.volume() / 10000.0f;
    Rng rng(cfg.seed, kLawnTree, k);
    const int num_trees = static_cast<int>(std::round(ha * cfg.lawn_tree_density_per_ha));
    for (int n = 0, tries = 0; n < num_trees && tries < 30 * num_trees; ++tries) {
      const Vector2f p = uniform_point(rng, area);
      Tree t = make_tree(cfg, p, 100000 + trees.size(), 3.5f);
      if (clearance(p, bs) < t.canopy_radius_m + 0.5f ||
          !free_of_trees(p, t.canopy_radius_m, trees, 0.8f))
        continue;
      trees.push_back(t);
      ++n;
    }
    Rng srng(cfg.seed, kShrub, k);
    const int num_shrubs = static_cast<int>(std::round(ha * cfg.shrub_density_per_ha));
    for (int n = 0, tries = 0; n < num_shrubs && tries < 30 * num_shrubs; ++tries) {
      const Shrub s = draw_shrub(srng, area);
      const float r = s.radii.x();
      if (clearance(s.p, bs) < r + 0.3f || near_a_trunk(s.p, r, trees)) continue;
      shrubs.push_back(s);
      ++n;
    }
  }
}

}  // namespace sim::gen::grid

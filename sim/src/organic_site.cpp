// The organic layout (docs/SCENES.md "Organic layout"): a rotated, jittered lattice of streets
// with some links removed (T-junctions), diagonals added (Y-junctions), curved links, several
// widths and cul-de-sacs; the faces of that network are the blocks (parks with footpaths,
// plazas, parking lots, built blocks whose buildings follow the street edges). The ground is a
// regular tile grid cut along the kerb and sidewalk lines (the zero sets of distance fields), on
// the terrain.
// This file holds the order of the steps (generate_organic); the steps are listed in
// organic_site.hpp.

#include "organic_site.hpp"

#include <algorithm>
#include <array>
#include <numeric>
#include <utility>

namespace sim::gen {

GeneratedSite generate_organic(const SceneGeneratorConfig& cfg, const Terrain& terrain) {
  using namespace organic;
  Plan plan{cfg, terrain, make_network(cfg), {}, {}, {}, {}, {}, {}, {}, 0, {}};
  for (std::vector<Vector2f>& face : network_faces(plan.net)) {
    std::vector<Vector2f> clipped = clip_to_square(face, cfg.size_m);
    if (clipped.size() < 3 || polygon_area(clipped) < 150.0f) continue;
    plan.blocks.push_back({std::move(clipped), SiteBlock::Kind::kBuilt});
  }
  // Block kinds, then at least one of each where there are enough blocks.
  for (std::size_t k = 0; k < plan.blocks.size(); ++k) {
    Rng rng(cfg.seed, kOrganicBlock, k);
    const float u = rng.uniform();
    SiteBlock::Kind& kind = plan.blocks[k].kind;
    if (u < cfg.park_fraction)
      kind = SiteBlock::Kind::kPark;
    else if (u < cfg.park_fraction + cfg.plaza_fraction)
      kind = SiteBlock::Kind::kPlaza;
    else if (u < cfg.park_fraction + cfg.plaza_fraction + cfg.parking_fraction)
      kind = SiteBlock::Kind::kParking;
    plan.block_lawn.push_back(rng.chance(cfg.lawn_fraction));
    plan.block_variant.push_back(rng.below(3));
  }
  std::vector<std::size_t> by_area(plan.blocks.size());
  std::iota(by_area.begin(), by_area.end(), 0);
  std::sort(by_area.begin(), by_area.end(), [&](std::size_t a, std::size_t b) {
    return polygon_area(plan.blocks[a].polygon_m) > polygon_area(plan.blocks[b].polygon_m);
  });
  if (plan.blocks.size() >= 6) {
    std::size_t next = 1;  // the largest stays as drawn
    for (const auto& [kind, wanted] : std::array<std::pair<SiteBlock::Kind, float>, 3>{
             {{SiteBlock::Kind::kParking, cfg.parking_fraction},
              {SiteBlock::Kind::kPark, cfg.park_fraction},
              {SiteBlock::Kind::kPlaza, cfg.plaza_fraction}}}) {
      const SiteBlock::Kind k = kind;
      if (wanted <= 0.0f || std::any_of(plan.blocks.begin(), plan.blocks.end(),
                                        [k](const SiteBlock& b) { return b.kind == k; }))
        continue;
      while (next < by_area.size() && plan.blocks[by_area[next]].kind != SiteBlock::Kind::kBuilt)
        ++next;
      if (next < by_area.size()) plan.blocks[by_area[next++]].kind = kind;
    }
  }
  add_cul_de_sacs(plan);
  plan.build_index();
  {
    std::vector<int> degree(plan.net.nodes.size(), 0);
    for (const auto& p : plan.net.pieces) {
      ++degree[static_cast<std::size_t>(p[0])];
      ++degree[static_cast<std::size_t>(p[1])];
    }
    for (std::size_t v = 0; v < degree.size(); ++v) {
      if (degree[v] >= 3) plan.junctions.push_back(plan.net.nodes[v]);
    }
  }
  for (std::size_t k = 0; k < plan.blocks.size(); ++k) {
    const SiteBlock::Kind kind = plan.blocks[k].kind;
    if (kind == SiteBlock::Kind::kParking) plan_parking(plan, static_cast<int>(k));
    if (kind == SiteBlock::Kind::kPark) plan_footpaths(plan, static_cast<int>(k));
  }
  for (std::size_t k = 0; k < plan.blocks.size(); ++k) {
    const SiteBlock::Kind kind = plan.blocks[k].kind;
    if (kind == SiteBlock::Kind::kBuilt || kind == SiteBlock::Kind::kParking)
      plan_buildings(plan, static_cast<int>(k));
  }
  std::vector<Tree> trees;
  std::vector<Shrub> shrubs;
  plan_vegetation(plan, trees, shrubs);

  GeneratedSite site;
  site.streets = route_graph(cfg, plan.net);
  site.blocks = plan.blocks;
  Scene& scene = site.scene;
  scene.bounds_m = Box2(Vector2f(0.0f, 0.0f), Vector2f(cfg.size_m, cfg.size_m));
  scene.terrain = terrain;
  Builder mb(scene.static_mesh);
  build_ground(mb, plan);
  build_buildings(mb, plan);
  build_vegetation(mb, cfg, terrain, trees, shrubs);
  add_prototypes(cfg, scene);
  place_objects(plan, trees, shrubs, scene);
  return site;
}

}  // namespace sim::gen

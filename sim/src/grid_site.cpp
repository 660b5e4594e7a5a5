// The grid layout's streets, blocks and street graph, and the order in which the layout is built
// (generate_grid). The other steps: grid_site.hpp.

#include "grid_site.hpp"

#include <algorithm>
#include <array>
#include <cmath>

namespace sim::gen {
namespace grid {
namespace {

// Street positions: half blocks at the site edges, blocks of block_min..block_max between road
// edges, then scaled so they fill the site exactly; centres snapped to 0.5 m.
Axis make_axis(const SceneGeneratorConfig& cfg, Rng rng) {
  const float w = cfg.road_width_m;
  std::vector<float> blocks{0.5f * rng.uniform(cfg.block_min_m, cfg.block_max_m)};
  const float last_half = 0.5f * rng.uniform(cfg.block_min_m, cfg.block_max_m);
  float total = blocks[0] + w + last_half;
  for (;;) {
    const float next = rng.uniform(cfg.block_min_m, cfg.block_max_m);
    const float n = static_cast<float>(blocks.size());
    const float scale_now = (cfg.size_m - n * w) / (total - n * w);
    const float scale_next = (cfg.size_m - (n + 1.0f) * w) / (total + w + next - (n + 1.0f) * w);
    if (std::abs(std::log(scale_next)) >= std::abs(std::log(scale_now)) || scale_next <= 0.0f)
      break;
    blocks.push_back(next);
    total += w + next;
  }
  blocks.push_back(last_half);
  const float n = static_cast<float>(blocks.size() - 1);
  const float scale = (cfg.size_m - n * w) / (total - n * w);
  Axis axis;
  axis.half_road = 0.5f * w;
  axis.size = cfg.size_m;
  float edge = 0.0f;
  for (std::size_t i = 0; i + 1 < blocks.size(); ++i) {
    edge += blocks[i] * scale;
    axis.centres.push_back(snap(edge + 0.5f * w));
    edge += w;
  }
  return axis;
}

std::vector<Block> make_blocks(const SceneGeneratorConfig& cfg, const Axis& ax, const Axis& ay) {
  std::vector<Block> blocks;
  const float sw = cfg.sidewalk_width_m;
  for (int j = 0; j < ay.num_lots(); ++j) {
    for (int i = 0; i < ax.num_lots(); ++i) {
      Block b;
      b.area = Box2(Vector2f(ax.lot_lo(i), ay.lot_lo(j)), Vector2f(ax.lot_hi(i), ay.lot_hi(j)));
      b.road = {i > 0, i<ax.num_lots() - 1, j> 0, j < ay.num_lots() - 1};
      b.interior = Box2(b.area.min() + Vector2f(b.road[0] ? sw : 0.0f, b.road[2] ? sw : 0.0f),
                        b.area.max() - Vector2f(b.road[1] ? sw : 0.0f, b.road[3] ? sw : 0.0f));
      Rng rng(cfg.seed, kBlockKind, blocks.size());
      b.park = rng.chance(cfg.park_fraction) || b.interior.sizes().minCoeff() < 10.0f;
      b.lawn = b.park || rng.chance(cfg.lawn_fraction);
      b.variant = rng.below(3);
      blocks.push_back(b);
    }
  }
  // At least one park and one block of buildings where there are two blocks.
  if (blocks.size() >= 2) {
    Rng rng(cfg.seed, kBlockKind, 1u << 20);
    const bool any_park =
        std::any_of(blocks.begin(), blocks.end(), [](const Block& b) { return b.park; });
    const bool any_built =
        std::any_of(blocks.begin(), blocks.end(), [](const Block& b) { return !b.park; });
    Block& pick = blocks[static_cast<std::size_t>(rng.below(static_cast<int>(blocks.size())))];
    if (!any_park) pick.park = pick.lawn = true;
    if (!any_built && pick.interior.sizes().minCoeff() >= 10.0f) pick.park = false;
  }
  return blocks;
}

// ---------------------------------------------------------------------------------------------
// The street graph: intersections (i, j) first, then the street ends, road_width / 2 inside the
// site; edges join consecutive nodes along each street.

StreetNetwork make_streets(const SceneGeneratorConfig& cfg, const Axis& ax, const Axis& ay) {
  StreetNetwork net;
  net.road_width_m = cfg.road_width_m;
  const int nx = static_cast<int>(ax.centres.size()), ny = static_cast<int>(ay.centres.size());
  for (int j = 0; j < ny; ++j) {
    for (int i = 0; i < nx; ++i)
      net.nodes_m.emplace_back(ax.centres[static_cast<std::size_t>(i)],
                               ay.centres[static_cast<std::size_t>(j)]);
  }
  const float inset = 0.5f * cfg.road_width_m;
  auto add_street = [&](std::vector<int> chain, const Vector2f& start, const Vector2f& end) {
    net.nodes_m.push_back(start);
    chain.insert(chain.begin(), static_cast<int>(net.nodes_m.size()) - 1);
    net.nodes_m.push_back(end);
    chain.push_back(static_cast<int>(net.nodes_m.size()) - 1);
    for (std::size_t k = 0; k + 1 < chain.size(); ++k)
      net.edges.emplace_back(chain[k], chain[k + 1]);
  };
  for (int i = 0; i < nx; ++i) {  // streets running north
    std::vector<int> chain;
    for (int j = 0; j < ny; ++j) chain.push_back(j * nx + i);
    const float x = ax.centres[static_cast<std::size_t>(i)];
    add_street(chain, Vector2f(x, inset), Vector2f(x, cfg.size_m - inset));
  }
  for (int j = 0; j < ny; ++j) {  // streets running east
    std::vector<int> chain;
    for (int i = 0; i < nx; ++i) chain.push_back(j * nx + i);
    const float y = ay.centres[static_cast<std::size_t>(j)];
    add_street(chain, Vector2f(inset, y), Vector2f(cfg.size_m - inset, y));
  }
  return net;
}

}  // namespace
}  // namespace grid

GeneratedSite generate_grid(const SceneGeneratorConfig& cfg, const Terrain& terrain) {
  using namespace grid;
  const Axis ax = make_axis(cfg, Rng(cfg.seed, kStreetsX));
  const Axis ay = make_axis(cfg, Rng(cfg.seed, kStreetsY));
  const std::vector<Block> blocks = make_blocks(cfg, ax, ay);
  Buildings buildings = plan_buildings(cfg, blocks);
  if (!terrain.flat()) place_on_terrain(terrain, buildings);

  std::vector<Tree> trees;
  std::vector<Shrub> shrubs;
  plan_street_trees(cfg, ax, ay, true, buildings, trees);
  plan_street_trees(cfg, ay, ax, false, buildings, trees);
  plan_lawn_vegetation(cfg, blocks, buildings, trees, shrubs);

  GeneratedSite site;
  site.streets = make_streets(cfg, ax, ay);
  site.arcades = buildings.arcades;
  Scene& scene = site.scene;
  scene.bounds_m = Box2(Vector2f(0.0f, 0.0f), Vector2f(cfg.size_m, cfg.size_m));
  scene.terrain = terrain;
  Builder mb(scene.static_mesh);
  build_ground(mb, GroundContext{cfg, ax, ay, blocks, buildings.arcades, terrain});
  for (const BuildingPlan& b : buildings.plans) build_building(mb, b, cfg.arcade_clear_height_m);
  build_vegetation(mb, cfg, terrain, trees, shrubs);
  add_prototypes(cfg, scene);
  place_vehicles(cfg, site.streets, scene);
  place_containers(cfg, blocks, buildings, trees, shrubs, scene);
  return site;
}

}  // namespace sim::gen

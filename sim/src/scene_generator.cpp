#include "sim/scene_generator.hpp"

#include <algorithm>
#include <array>
#include <cmath>
#include <limits>
#include <stdexcept>
#include <string_view>

#include "generator_parts.hpp"

namespace sim {
namespace {

using namespace gen;

// ---------------------------------------------------------------------------------------------
// Layout: street centre lines along both axes, the lots between them, blocks.

// One axis of the grid: street centre lines and the lots between their road edges.
struct Axis {
  std::vector<float> centres;  // m, increasing
  float half_road = 4.0f;
  float size = 200.0f;
  int num_lots() const { return static_cast<int>(centres.size()) + 1; }
  float lot_lo(int k) const {
    return k == 0 ? 0.0f : centres[static_cast<std::size_t>(k - 1)] + half_road;
  }
  float lot_hi(int k) const {
    return k == num_lots() - 1 ? size : centres[static_cast<std::size_t>(k)] - half_road;
  }
  int road_at(float v) const {  // street index whose road strip contains v, or -1
    for (std::size_t i = 0; i < centres.size(); ++i) {
      if (std::abs(v - centres[i]) < half_road) return static_cast<int>(i);
    }
    return -1;
  }
  int lot_at(float v) const {
    return static_cast<int>(std::upper_bound(centres.begin(), centres.end(), v) - centres.begin());
  }
};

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

struct Block {
  Box2 area;                   // between road edges (or the site's edge)
  Box2 interior;               // inside the sidewalks
  std::array<bool, 4> road{};  // road along the west, east, south, north side
  bool park = false;           // lawn with trees, no buildings
  bool lawn = false;           // open ground is grass (else paved plaza)
  int variant = 0;             // material variant of its sidewalk and grass
};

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
// Buildings: a footprint is a small grid of cells (xs × ys) of which some are occupied; an
// occupied cell can have an open ground storey (arcade). Rectangles have 1 cell, L-shapes 3 of
// 2×2, courtyards 8 of 3×3.

struct BuildingPlan {
  std::vector<float> xs, ys;   // cell edges, world m
  std::vector<char> occupied;  // row-major, (xs.size()-1) per row
  std::vector<char> open;      // ground storey open on pillars
  float base_z = 0.0f, top_z = 0.0f;
  int block = 0;
  int style = 0;  // wall material: 0 brick, 1 plaster, 2 concrete + glass bands
  int roof = 0;
  Box2 box() const {
    return Box2(Vector2f(xs.front(), ys.front()), Vector2f(xs.back(), ys.back()));
  }
  int nx() const { return static_cast<int>(xs.size()) - 1; }
  int ny() const { return static_cast<int>(ys.size()) - 1; }
  bool occ(int i, int j) const {
    return i >= 0 && j >= 0 && i < nx() && j < ny() &&
           occupied[static_cast<std::size_t>(j * nx() + i)];
  }
  bool opn(int i, int j) const { return occ(i, j) && open[static_cast<std::size_t>(j * nx() + i)]; }
};

void set_grid(BuildingPlan& b, std::vector<float> xs, std::vector<float> ys) {
  b.xs = std::move(xs);
  b.ys = std::move(ys);
  b.occupied.assign(static_cast<std::size_t>(b.nx() * b.ny()), 1);
  b.open.assign(b.occupied.size(), 0);
}

void split_lot(const Box2& lot, int depth, Rng& rng, std::vector<Box2>& out) {
  const Vector2f size = lot.sizes();
  const int axis = size.x() >= size.y() ? 0 : 1;
  if (depth >= 2 || size[axis] < 32.0f) {
    out.push_back(lot);
    return;
  }
  const float cut = snap(lot.min()[axis] + size[axis] * rng.uniform(0.4f, 0.6f));
  Box2 a = lot, b = lot;
  a.max()[axis] = cut;
  b.min()[axis] = cut;
  split_lot(a, depth + 1, rng, out);
  split_lot(b, depth + 1, rng, out);
}

BuildingPlan plan_building(const SceneGeneratorConfig& cfg, const Box2& fp, int block, Rng& rng) {
  BuildingPlan b;
  b.block = block;
  b.base_z = cfg.kerb_height_m;
  const float t = rng.uniform();
  b.top_z = b.base_z + snap(cfg.building_min_height_m +
                            (cfg.building_max_height_m - cfg.building_min_height_m) * t * t);
  b.style = rng.below(3);
  b.roof = rng.below(3);
  const float x0 = fp.min().x(), y0 = fp.min().y(), x1 = fp.max().x(), y1 = fp.max().y();
  const float shape = rng.uniform();
  const float wing = snap(rng.uniform(6.0f, 9.0f));
  const float fx = rng.uniform(0.4f, 0.6f), fy = rng.uniform(0.4f, 0.6f);
  const int corner = rng.below(4);
  if (shape < 0.3f && fp.sizes().minCoeff() >= 2.0f * wing + 6.0f) {  // courtyard
    set_grid(b, {x0, x0 + wing, x1 - wing, x1}, {y0, y0 + wing, y1 - wing, y1});
    b.occupied[4] = 0;
  } else if (shape < 0.65f && fp.sizes().minCoeff() >= 10.0f) {  // L-shape
    set_grid(b, {x0, snap(x0 + fx * (x1 - x0)), x1}, {y0, snap(y0 + fy * (y1 - y0)), y1});
    b.occupied[static_cast<std::size_t>(corner)] = 0;
  } else {
    set_grid(b, {x0, x1}, {y0, y1});
  }
  return b;
}

// Turns `b` into a rectangle whose ground storey along `side` (0 W, 1 E, 2 S, 3 N) is an arcade:
// a row of open cells, one pillar span (~4 m) each, 3 m deep.
Arcade make_arcade(const SceneGeneratorConfig& cfg, BuildingPlan& b, int side) {
  const Box2 fp = b.box();
  const int along = side < 2 ? 1 : 0;  // the axis the arcade runs along
  const float depth = 3.0f;
  const int spans = std::max(2, static_cast<int>(std::round(fp.sizes()[along] / 4.0f)));
  std::vector<float> run, across;
  for (int k = 0; k <= spans; ++k) {
    run.push_back(fp.min()[along] +
                  fp.sizes()[along] * static_cast<float>(k) / static_cast<float>(spans));
  }
  const float lo = fp.min()[1 - along], hi = fp.max()[1 - along];
  const bool at_low = side == 0 || side == 2;
  across = {lo, at_low ? lo + depth : hi - depth, hi};
  if (along == 0)
    set_grid(b, run, across);
  else
    set_grid(b, across, run);
  for (int j = 0; j < b.ny(); ++j) {
    for (int i = 0; i < b.nx(); ++i) {
      const int a = along == 0 ? j : i;  // index across the arcade
      b.open[static_cast<std::size_t>(j * b.nx() + i)] = (at_low ? a == 0 : a == 1);
    }
  }
  b.top_z = std::max(b.top_z, b.base_z + cfg.arcade_clear_height_m + 3.5f);
  Arcade arcade;
  const float mid = at_low ? lo + 0.5f * depth : hi - 0.5f * depth;
  Vector2f a, c;
  a[along] = fp.min()[along];
  c[along] = fp.max()[along];
  a[1 - along] = c[1 - along] = mid;
  arcade.passage_a_m = a;
  arcade.passage_b_m = c;
  Box2 area = fp;
  if (at_low)
    area.max()[1 - along] = lo + depth;
  else
    area.min()[1 - along] = hi - depth;
  arcade.area_m = area;
  arcade.floor_z_m = b.base_z;
  arcade.clear_height_m = cfg.arcade_clear_height_m;
  arcade.roof_z_m = b.top_z;
  return arcade;
}

// The side of block `blk` with a road that is nearest to `fp`, or south when none has one.
int street_side(const Block& blk, const Box2& fp) {
  const std::array<float, 4> gap{
      fp.min().x() - blk.area.min().x(), blk.area.max().x() - fp.max().x(),
      fp.min().y() - blk.area.min().y(), blk.area.max().y() - fp.max().y()};
  int best = 2;
  float best_gap = std::numeric_limits<float>::infinity();
  for (int s = 0; s < 4; ++s) {
    if (blk.road[static_cast<std::size_t>(s)] && gap[static_cast<std::size_t>(s)] < best_gap) {
      best = s;
      best_gap = gap[static_cast<std::size_t>(s)];
    }
  }
  return best;
}

struct Buildings {
  float size_m = 0.0f;  // the site's
  std::vector<BuildingPlan> plans;
  std::vector<Arcade> arcades;
};

Buildings plan_buildings(const SceneGeneratorConfig& cfg, const std::vector<Block>& blocks) {
  Buildings out;
  out.size_m = cfg.size_m;
  for (std::size_t k = 0; k < blocks.size(); ++k) {
    if (blocks[k].park) continue;
    Rng rng(cfg.seed, kBlockLayout, k);
    std::vector<Box2> lots;
    split_lot(blocks[k].interior, 0, rng, lots);
    for (const Box2& lot : lots) {
      const Vector2f lo(snap(lot.min().x() + rng.uniform(1.0f, 4.0f)),
                        snap(lot.min().y() + rng.uniform(1.0f, 4.0f)));
      const Vector2f hi(snap(lot.max().x() - rng.uniform(1.0f, 4.0f)),
                        snap(lot.max().y() - rng.uniform(1.0f, 4.0f)));
      if ((hi - lo).minCoeff() < 6.0f) continue;
      out.plans.push_back(plan_building(cfg, Box2(lo, hi), static_cast<int>(k), rng));
    }
  }
  // Arcades: on the first num_arcades buildings (in a seeded order) at least 10 m a side.
  std::vector<std::size_t> order(out.plans.size());
  for (std::size_t i = 0; i < order.size(); ++i) order[i] = i;
  Rng rng(cfg.seed, kArcadePick);
  for (std::size_t i = order.size(); i > 1; --i)
    std::swap(order[i - 1], order[static_cast<std::size_t>(rng.below(static_cast<int>(i)))]);
  for (std::size_t i : order) {
    if (static_cast<int>(out.arcades.size()) >= cfg.num_arcades) break;
    BuildingPlan& b = out.plans[i];
    if (b.box().sizes().minCoeff() < 10.0f) continue;
    out.arcades.push_back(
        make_arcade(cfg, b, street_side(blocks[static_cast<std::size_t>(b.block)], b.box())));
  }
  return out;
}

// On sloped terrain a building stands on a level base at the lowest ground point under its
// footprint (the foundation shows on the downhill side), its roof raised by the footprint's
// rise; an arcade's floor and roof go with it.
void place_on_terrain(const Terrain& terrain, Buildings& bs) {
  for (BuildingPlan& b : bs.plans) {
    const Box2 fp = b.box();
    float lo = std::numeric_limits<float>::infinity(), hi = -lo;
    for (int j = 0; j <= 4; ++j) {
      for (int i = 0; i <= 4; ++i) {
        const Vector2f p =
            fp.min() + fp.sizes().cwiseProduct(
                           Vector2f(0.25f * static_cast<float>(i), 0.25f * static_cast<float>(j)));
        lo = std::min(lo, terrain.height(p));
        hi = std::max(hi, terrain.height(p));
      }
    }
    for (Arcade& a : bs.arcades) {
      if (fp.contains(a.area_m)) {
        a.floor_z_m += lo;
        a.roof_z_m += hi;
      }
    }
    b.base_z += lo;
    b.top_z += hi;
  }
}

// Walls of a building between z0 and z1, in the building's style (glass bands per 3 m storey).
void facade(Builder& mb, const BuildingPlan& b, const Vector2f& p, const Vector2f& q, float z0,
            float z1) {
  static constexpr std::array<std::string_view, 3> kWalls{"building_brick", "building_plaster",
                                                          "building_concrete"};
  const std::uint16_t wall = mb.material(kWalls[static_cast<std::size_t>(b.style)]);
  if (b.style != 2) {
    mb.wall(p, q, z0, z1, wall);
    return;
  }
  const std::uint16_t glass = mb.material("building_glass");
  for (float s = b.base_z; s < z1; s += 3.0f) {
    mb.wall(p, q, std::max(z0, s), std::min(z1, s + 1.1f), wall);
    mb.wall(p, q, std::max(z0, s + 1.1f), std::min(z1, s + 3.0f), glass);
  }
}

void build_building(Builder& mb, const BuildingPlan& b, float clear_height_m) {
  static constexpr std::array<std::string_view, 3> kRoofs{
      "building_roof_tar", "building_roof_gravel", "building_roof_tile"};
  const std::uint16_t roof = mb.material(kRoofs[static_cast<std::size_t>(b.roof)]);
  const std::uint16_t concrete = mb.material("building_concrete");
  const float z_open = b.base_z + clear_height_m;
  for (int j = 0; j < b.ny(); ++j) {
    for (int i = 0; i < b.nx(); ++i) {
      if (!b.occ(i, j)) continue;
      const float x0 = b.xs[static_cast<std::size_t>(i)],
                  x1 = b.xs[static_cast<std::size_t>(i + 1)];
      const float y0 = b.ys[static_cast<std::size_t>(j)],
                  y1 = b.ys[static_cast<std::size_t>(j + 1)];
      const Box2 cell(Vector2f(x0, y0), Vector2f(x1, y1));
      mb.horizontal(cell, b.top_z, true, roof);
      if (b.opn(i, j)) mb.horizontal(cell, z_open, false, concrete);
      // Sides W, E, S, N; each wall runs so that its outside is to its right.
      const std::array<std::array<int, 2>, 4> nb{{{i - 1, j}, {i + 1, j}, {i, j - 1}, {i, j + 1}}};
      const std::array<std::array<Vector2f, 2>, 4> edge{{{Vector2f(x0, y1), Vector2f(x0, y0)},
                                                         {Vector2f(x1, y0), Vector2f(x1, y1)},
                                                         {Vector2f(x0, y0), Vector2f(x1, y0)},
                                                         {Vector2f(x1, y1), Vector2f(x0, y1)}}};
      for (std::size_t s = 0; s < 4; ++s) {
        const auto [ni, nj] = nb[s];
        if (!b.occ(ni, nj))
          facade(mb, b, edge[s][0], edge[s][1], b.opn(i, j) ? z_open : b.base_z, b.top_z);
        else if (b.opn(ni, nj) && !b.opn(i, j))
          facade(mb, b, edge[s][0], edge[s][1], b.base_z, z_open);
      }
    }
  }
  // Pillars at the grid nodes that touch open cells but no closed one.
  for (int j = 0; j <= b.ny(); ++j) {
    for (int i = 0; i <= b.nx(); ++i) {
      bool any_open = false, any_closed = false;
      for (int dj = -1; dj <= 0; ++dj) {
        for (int di = -1; di <= 0; ++di) {
          any_open |= b.opn(i + di, j + dj);
          any_closed |= b.occ(i + di, j + dj) && !b.opn(i + di, j + dj);
        }
      }
      if (!any_open || any_closed) continue;
      const Vector3f c(b.xs[static_cast<std::size_t>(i)], b.ys[static_cast<std::size_t>(j)], 0.0f);
      mb.box(c + Vector3f(-0.2f, -0.2f, b.base_z), c + Vector3f(0.2f, 0.2f, z_open), concrete,
             false);
    }
  }
}

// ---------------------------------------------------------------------------------------------
// Ground: one rectilinear grid over the whole site whose lines include every road, sidewalk and
// arcade edge, so each cell is one surface; roads at z = 0, all else on the kerb; vertical kerb
// faces where the two meet. Closed: every xy of the site is covered exactly once.

std::vector<float> grid_lines(std::vector<float> cuts, float size, float max_cell) {
  cuts.push_back(0.0f);
  cuts.push_back(size);
  for (float& c : cuts) c = std::clamp(c, 0.0f, size);
  std::sort(cuts.begin(), cuts.end());
  cuts.erase(std::unique(cuts.begin(), cuts.end(), [](float a, float b) { return b - a < 1e-3f; }),
             cuts.end());
  std::vector<float> lines;
  for (std::size_t k = 0; k + 1 < cuts.size(); ++k) {
    const int n =
        std::max(1, static_cast<int>(std::ceil((cuts[k + 1] - cuts[k]) / max_cell - 1e-4f)));
    for (int s = 0; s < n; ++s)
      lines.push_back(cuts[k] +
                      (cuts[k + 1] - cuts[k]) * static_cast<float>(s) / static_cast<float>(n));
  }
  lines.push_back(cuts.back());
  return lines;
}

std::vector<float> cuts_along(const Axis& axis, float sidewalk_m,
                              const std::vector<Arcade>& arcades, int dim) {
  std::vector<float> cuts;
  for (const float c : axis.centres) {
    for (const float d : {axis.half_road, axis.half_road + sidewalk_m}) {
      cuts.push_back(c - d);
      cuts.push_back(c + d);
    }
  }
  for (const Arcade& a : arcades) {
    cuts.push_back(a.area_m.min()[dim]);
    cuts.push_back(a.area_m.max()[dim]);
  }
  return cuts;
}

struct GroundContext {
  const SceneGeneratorConfig& cfg;
  const Axis& ax;
  const Axis& ay;
  const std::vector<Block>& blocks;
  const std::vector<Arcade>& arcades;
  const Terrain& terrain;
};

// The material of the ground at cell centre p; `raised` tells whether it is off the road.
std::string_view ground_material(const GroundContext& g, const Vector2f& p, bool& raised) {
  static constexpr std::array<std::string_view, 3> kRoads{"road_asphalt", "road_worn",
                                                          "road_patched"};
  static constexpr std::array<std::string_view, 3> kGrass{"grass_lawn", "grass_meadow",
                                                          "grass_dry"};
  const int rx = g.ax.road_at(p.x()), ry = g.ay.road_at(p.y());
  raised = rx < 0 && ry < 0;
  if (rx >= 0 && ry >= 0) return kRoads[0];  // intersection
  if (rx >= 0 || ry >= 0) {                  // a street segment: variant per segment
    const std::uint64_t id =
        rx >= 0 ? static_cast<std::uint64_t>(rx * 1000 + g.ay.lot_at(p.y()))
                : static_cast<std::uint64_t>(500000 + ry * 1000 + g.ax.lot_at(p.x()));
    Rng rng(g.cfg.seed, kRoadVariant, id);
    return kRoads[static_cast<std::size_t>(rng.chance(0.5f) ? 0 : 1 + rng.below(2))];
  }
  const Block& b =
      g.blocks[static_cast<std::size_t>(g.ay.lot_at(p.y()) * g.ax.num_lots() + g.ax.lot_at(p.x()))];
  if (!b.interior.contains(p)) return b.variant == 0 ? "sidewalk_concrete" : "sidewalk_paving";
  for (const Arcade& a : g.arcades) {
    if (a.area_m.contains(p)) return "sidewalk_paving";
  }
  if (b.lawn) return kGrass[static_cast<std::size_t>(b.variant)];
  return "sidewalk_plaza";
}

void build_ground(Builder& mb, const GroundContext& g) {
  const std::vector<float> xs = grid_lines(cuts_along(g.ax, g.cfg.sidewalk_width_m, g.arcades, 0),
                                           g.cfg.size_m, g.cfg.ground_cell_m);
  const std::vector<float> ys = grid_lines(cuts_along(g.ay, g.cfg.sidewalk_width_m, g.arcades, 1),
                                           g.cfg.size_m, g.cfg.ground_cell_m);
  const int nx = static_cast<int>(xs.size()) - 1, ny = static_cast<int>(ys.size()) - 1;
  std::vector<int> ids(static_cast<std::size_t>((nx + 1) * (ny + 1) * 2), -1);
  auto vid = [&](int i, int j, bool raised) {
    int& id = ids[static_cast<std::size_t>((j * (nx + 1) + i) * 2 + (raised ? 1 : 0))];
    if (id < 0) {
      const Vector2f p(xs[static_cast<std::size_t>(i)], ys[static_cast<std::size_t>(j)]);
      const float z = raised ? g.cfg.kerb_height_m : 0.0f;
      id = mb.vertex(Vector3f(p.x(), p.y(), g.terrain.flat() ? z : z + g.terrain.height(p)));
    }
    return id;
  };
  std::vector<char> level(static_cast<std::size_t>(nx * ny));
  for (int j = 0; j < ny; ++j) {
    for (int i = 0; i < nx; ++i) {
      const Vector2f c(
          0.5f * (xs[static_cast<std::size_t>(i)] + xs[static_cast<std::size_t>(i + 1)]),
          0.5f * (ys[static_cast<std::size_t>(j)] + ys[static_cast<std::size_t>(j + 1)]));
      bool raised = false;
      const std::uint16_t m = mb.material(ground_material(g, c, raised));
      level[static_cast<std::size_t>(j * nx + i)] = raised;
      mb.quad(vid(i, j, raised), vid(i + 1, j, raised), vid(i + 1, j + 1, raised),
              vid(i, j + 1, raised), m);
    }
  }
  // Kerb faces, facing the road.
  const std::uint16_t kerb = mb.material("sidewalk_kerb");
  auto lv = [&](int i, int j) { return level[static_cast<std::size_t>(j * nx + i)] != 0; };
  for (int j = 0; j < ny; ++j) {
    for (int i = 0; i + 1 < nx; ++i) {
      if (lv(i, j) == lv(i + 1, j)) continue;
      const int ja = lv(i, j) ? j : j + 1, jb = lv(i, j) ? j + 1 : j;  // outside to the right
      mb.quad(vid(i + 1, ja, false), vid(i + 1, jb, false), vid(i + 1, jb, true),
              vid(i + 1, ja, true), kerb);
    }
  }
  for (int j = 0; j + 1 < ny; ++j) {
    for (int i = 0; i < nx; ++i) {
      if (lv(i, j) == lv(i, j + 1)) continue;
      const int ia = lv(i, j) ? i + 1 : i, ib = lv(i, j) ? i : i + 1;
      mb.quad(vid(ia, j + 1, false), vid(ib, j + 1, false), vid(ib, j + 1, true),
              vid(ia, j + 1, true), kerb);
    }
  }
}

// ---------------------------------------------------------------------------------------------
// Vegetation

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

bool free_of_trees(const Vector2f& p, float r, const std::vector<Tree>& trees, float factor) {
  return std::none_of(trees.begin(), trees.end(), [&](const Tree& t) {
    return (t.p - p).norm() < factor * (r + t.canopy_radius_m);
  });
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
      const Vector2f p(rng.uniform(area.min().x(), area.max().x()),
                       rng.uniform(area.min().y(), area.max().y()));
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
      const Vector2f p(srng.uniform(area.min().x(), area.max().x()),
                       srng.uniform(area.min().y(), area.max().y()));
      const float r = srng.uniform(0.6f, 1.3f);
      const Shrub s{p, Vector3f(r, r * srng.uniform(0.7f, 1.3f), srng.uniform(0.5f, 1.0f)),
                    srng.below(2)};
      const bool near_trunk = std::any_of(
          trees.begin(), trees.end(), [&](const Tree& t) { return (t.p - p).norm() < r + 0.6f; });
      if (clearance(p, bs) < r + 0.3f || near_trunk) continue;
      shrubs.push_back(s);
      ++n;
    }
  }
}

// ---------------------------------------------------------------------------------------------
// Placed objects: vehicles parked at the road edges, containers inside blocks.

struct Slot {
  Vector2f p;
  Vector2f dir;  // travel direction of the lane it is in
};

// Parking slots, 7 m long, along the right-hand road edge of every street segment.
std::vector<Slot> parking_slots(const SceneGeneratorConfig& cfg, const StreetNetwork& streets) {
  const float clear_crossing = 0.5f * cfg.road_width_m + cfg.sidewalk_width_m + 1.0f;
  std::vector<Slot> slots;
  std::vector<int> degree(streets.nodes_m.size(), 0);
  for (const auto& [a, b] : streets.edges) {
    ++degree[static_cast<std::size_t>(a)];
    ++degree[static_cast<std::size_t>(b)];
  }
  for (const auto& [a, b] : streets.edges) {
    const Vector2f pa = streets.nodes_m[static_cast<std::size_t>(a)],
                   pb = streets.nodes_m[static_cast<std::size_t>(b)];
    const float len = (pb - pa).norm();
    const float s0 = degree[static_cast<std::size_t>(a)] > 1 ? clear_crossing : 1.0f;
    const float s1 = len - (degree[static_cast<std::size_t>(b)] > 1 ? clear_crossing : 1.0f);
    const int n = static_cast<int>(std::floor((s1 - s0) / 7.0f));
    const Vector2f u = (pb - pa) / len;
    for (const float dir : {1.0f, -1.0f}) {
      for (int k = 0; k < n; ++k)
        slots.push_back({pa + u * (s0 + 3.5f + 7.0f * static_cast<float>(k)), dir * u});
    }
  }
  return slots;
}

void place_vehicles(const SceneGeneratorConfig& cfg, const StreetNetwork& streets, Scene& scene) {
  static constexpr std::array<std::string_view, 4> kCars{"car_red", "car_blue", "car_silver",
                                                         "car_black"};
  std::vector<Slot> slots = parking_slots(cfg, streets);
  std::vector<std::size_t> order(slots.size());
  for (std::size_t i = 0; i < order.size(); ++i) order[i] = i;
  Rng rng(cfg.seed, kVehicleSlot);
  for (std::size_t i = order.size(); i > 1; --i)
    std::swap(order[i - 1], order[static_cast<std::size_t>(rng.below(static_cast<int>(i)))]);
  order.resize(std::min(order.size(), static_cast<std::size_t>(cfg.num_vehicles)));
  std::sort(order.begin(), order.end());
  int cars = 0, vans = 0;
  for (std::size_t k = 0; k < order.size(); ++k) {
    Rng type(cfg.seed, kVehicleType, k);
    const bool van = type.chance(0.2f);
    const Slot& s = slots[order[k]];
    const float half_width = van ? 1.0f : 0.9f;
    const Vector2f right(s.dir.y(), -s.dir.x());
    SceneObject o;
    o.id = van ? "van_" + std::to_string(vans++) : "car_" + std::to_string(cars++);
    o.mesh = van ? "van_white" : std::string(kCars[static_cast<std::size_t>(type.below(4))]);
    o.position_m = s.p + right * (0.5f * cfg.road_width_m - half_width - 0.25f);
    o.yaw_rad = std::atan2(s.dir.y(), s.dir.x());
    scene.objects.push_back(o);
  }
}

// Containers on open ground inside blocks of buildings (parks as a fallback), clear of
// buildings, trees and shrubs.
void place_containers(const SceneGeneratorConfig& cfg, const std::vector<Block>& blocks,
                      const Buildings& bs, const std::vector<Tree>& trees,
                      const std::vector<Shrub>& shrubs, Scene& scene) {
  static constexpr std::array<std::string_view, 3> kContainers{"container_rust", "container_blue",
                                                               "container_green"};
  std::vector<std::size_t> candidates;
  for (const bool park : {false, true}) {
    for (std::size_t k = 0; k < blocks.size(); ++k) {
      if (blocks[k].park == park) candidates.push_back(k);
    }
  }
  Rng rng(cfg.seed, kContainer);
  std::vector<std::pair<Vector2f, float>> placed;  // centre, radius of its bounding circle
  const float r = 3.3f;
  for (int tries = 0; static_cast<int>(placed.size()) < cfg.num_containers &&
                      tries < 200 * std::max(1, cfg.num_containers);
       ++tries) {
    const Block& b = blocks[candidates[static_cast<std::size_t>(tries / 50) % candidates.size()]];
    const Box2 area(b.interior.min() + Vector2f(r, r), b.interior.max() - Vector2f(r, r));
    if (area.isEmpty()) continue;
    const Vector2f p(rng.uniform(area.min().x(), area.max().x()),
                     rng.uniform(area.min().y(), area.max().y()));
    const float yaw = rng.chance(0.5f) ? 0.0f : 0.5f * kPi;
    const int paint = rng.below(3);
    const bool blocked =
        clearance(p, bs) < r + 0.5f ||
        std::any_of(
            trees.begin(), trees.end(),
            [&](const Tree& t) { return (t.p - p).norm() < r + t.canopy_radius_m + 0.3f; }) ||
        std::any_of(shrubs.begin(), shrubs.end(),
                    [&](const Shrub& s) { return (s.p - p).norm() < r + s.radii.x(); }) ||
        std::any_of(placed.begin(), placed.end(),
                    [&](const auto& c) { return (c.first - p).norm() < 2.0f * r + 1.0f; });
    if (blocked) continue;
    placed.emplace_back(p, r);
    SceneObject o;
    o.id = "container_" + std::to_string(placed.size() - 1);
    o.mesh = std::string(kContainers[static_cast<std::size_t>(paint)]);
    o.position_m = p;
    o.yaw_rad = yaw;
    scene.objects.push_back(o);
  }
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

bool check(bool ok, const char* message, std::string* why) {
  if (!ok && why != nullptr) *why = message;
  return ok;
}

}  // namespace

namespace gen {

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

}  // namespace gen

float distance_to_centre_line(const StreetNetwork& streets, const Eigen::Vector2f& p_world) {
  float best = std::numeric_limits<float>::infinity();
  for (const auto& [a, b] : streets.edges) {
    const Vector2f pa = streets.nodes_m[static_cast<std::size_t>(a)],
                   pb = streets.nodes_m[static_cast<std::size_t>(b)];
    const Vector2f d = pb - pa;
    const float len2 = d.squaredNorm();
    const float t = len2 > 0.0f ? std::clamp((p_world - pa).dot(d) / len2, 0.0f, 1.0f) : 0.0f;
    best = std::min(best, (p_world - (pa + t * d)).norm());
  }
  return best;
}

bool is_drivable(const StreetNetwork& streets, const Eigen::Vector2f& p_world, float margin_m) {
  for (std::size_t k = 0; k < streets.edges.size(); ++k) {
    const auto [a, b] = streets.edges[k];
    const Vector2f pa = streets.nodes_m[static_cast<std::size_t>(a)],
                   pb = streets.nodes_m[static_cast<std::size_t>(b)];
    const Vector2f d = pb - pa;
    const float len2 = d.squaredNorm();
    const float t = len2 > 0.0f ? std::clamp((p_world - pa).dot(d) / len2, 0.0f, 1.0f) : 0.0f;
    if ((p_world - (pa + t * d)).norm() <= 0.5f * streets.width_of(k) - margin_m) return true;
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
  std::string why;
  if (!cfg.IsValid(&why)) throw std::invalid_argument("SceneGeneratorConfig: " + why);
  const Terrain terrain = make_terrain(cfg.seed, cfg.max_grade, cfg.size_m);
  if (cfg.layout == SiteLayout::kOrganic) return gen::generate_organic(cfg, terrain);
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

}  // namespace sim

// The grid layout's buildings: a footprint per lot (rectangles, L-shapes, courtyards), arcades
// on the street side of some, a level base on sloped terrain, and their walls, roofs and pillars.

#include <algorithm>
#include <array>
#include <cmath>
#include <limits>
#include <string_view>

#include "grid_site.hpp"

namespace sim::gen::grid {
namespace {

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

}  // namespace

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
  for (std::size_t i : shuffled_indices(out.plans.size(), Rng(cfg.seed, kArcadePick))) {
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

void build_building(Builder& mb, const BuildingPlan& b, float clear_height_m) {
  const std::uint16_t roof = mb.material(kRoofMaterials[static_cast<std::size_t>(b.roof)]);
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
          facade(mb, b.style, b.base_z, edge[s][0], edge[s][1], b.opn(i, j) ? z_open : b.base_z,
                 b.top_z);
        else if (b.opn(ni, nj) && !b.opn(i, j))
          facade(mb, b.style, b.base_z, edge[s][0], edge[s][1], b.base_z, z_open);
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

}  // namespace sim::gen::grid

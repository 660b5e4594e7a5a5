// What stands in the organic layout's blocks: cul-de-sacs, parking lots, footpaths over park
// lawns and buildings along the street edges (planned), and the buildings' walls and roofs
// (built).

#include <algorithm>
#include <array>
#include <cmath>
#include <numeric>
#include <string_view>

#include "organic_site.hpp"

namespace sim::gen::organic {

void add_cul_de_sacs(Plan& plan) {
  const SceneGeneratorConfig& cfg = plan.cfg;
  int made = 0;
  for (const std::size_t k :
       shuffled_indices(plan.blocks.size(), Rng(cfg.seed, kOrganicCulDeSac))) {
    if (made >= cfg.num_cul_de_sacs) break;
    if (plan.blocks[k].kind != SiteBlock::Kind::kBuilt ||
        polygon_area(plan.blocks[k].polygon_m) < 1800.0f)
      continue;
    const auto sides = plan.street_sides(static_cast<int>(k));
    if (sides.empty()) continue;
    const auto& s = *std::max_element(sides.begin(), sides.end(), [](const auto& x, const auto& y) {
      return Vector2f(x[2] - x[0], x[3] - x[1]).norm() < Vector2f(y[2] - y[0], y[3] - y[1]).norm();
    });
    const Vector2f a(s[0], s[1]), b(s[2], s[3]);
    if ((b - a).norm() < 20.0f) continue;
    const Vector2f m = 0.5f * (a + b), inward = left_of((b - a).normalized());
    const float w = std::max(5.5f, 0.75f * cfg.road_width_m), radius = std::max(6.0f, w);
    // As deep as the block allows: the circle and its sidewalk clear of every other street.
    float depth = 0.0f;
    for (float d = 12.0f; d < 60.0f; d += 1.0f) {
      const Vector2f e = m + inward * d;
      if (!inside_polygon(plan.blocks[k].polygon_m, e)) break;
      float other = kInf;
      for (std::size_t q = 0; q < plan.net.pieces.size(); ++q) {
        if (segment_distance(m, plan.net.a(q), plan.net.b(q)) < 0.5f)
          continue;  // the street it leaves
        other = std::min(
            other, segment_distance(e, plan.net.a(q), plan.net.b(q)) - 0.5f * plan.net.width[q]);
      }
      if (other < radius + 2.0f * cfg.sidewalk_width_m + 14.0f) break;
      depth = d;
    }
    depth = std::min(depth, 40.0f);
    if (depth < 14.0f) continue;
    const int start = plan.net.add_node(m), end = plan.net.add_node(m + inward * depth);
    plan.net.add_piece(start, end, w, 5000 + made);
    plan.net.circles.push_back(m + inward * depth);
    plan.net.circle_radius.push_back(radius);
    // The street it leaves is split at its mouth, so the mouth is a node of the graph.
    const std::size_t q = plan.nearest_piece(m);
    const std::array<int, 2> old = plan.net.pieces[q];
    plan.net.pieces[q] = {old[0], start};
    plan.net.add_piece(start, old[1], plan.net.width[q], plan.net.street[q]);
    ++made;
  }
}

void plan_parking(Plan& plan, int block) {
  const SceneGeneratorConfig& cfg = plan.cfg;
  auto sides = plan.street_sides(block);
  std::sort(sides.begin(), sides.end(), [](const auto& x, const auto& y) {
    return Vector2f(x[2] - x[0], x[3] - x[1]).norm() > Vector2f(y[2] - y[0], y[3] - y[1]).norm();
  });
  for (const auto& s : sides) {
    const Vector2f a(s[0], s[1]), b(s[2], s[3]);
    const float len = (b - a).norm();
    const int bays = std::min(18, static_cast<int>(std::floor((len - 2.0f * s[4] - 8.0f) / 2.5f)));
    if (bays < 6) continue;
    const Vector2f u = (b - a) / len;
    for (const float depth : {16.0f, 11.0f}) {  // two rows of bays and the aisle, or one
      Rect r;
      r.u = u;
      r.v = left_of(u);
      r.length = 2.5f * static_cast<float>(bays);
      r.depth = depth;
      r.origin = a + u * (0.5f * (len - r.length)) + r.v * (0.5f * s[4] + cfg.sidewalk_width_m);
      // The lot touches its own sidewalk; the rest of it must be clear.
      Rect inner = r;
      inner.origin += r.v * 1.0f;
      inner.depth -= 1.0f;
      if (!plan.fits(inner, block, 0.3f)) continue;
      plan.lots.push_back(r);
      return;
    }
  }
}

void plan_footpaths(Plan& plan, int block) {
  const std::vector<Vector2f>& poly = plan.blocks[static_cast<std::size_t>(block)].polygon_m;
  Vector2f c = Vector2f::Zero();
  for (const Vector2f& p : poly) c += p;
  c /= static_cast<float>(poly.size());
  if (!inside_polygon(poly, c)) return;
  const auto sides = plan.street_sides(block);
  Rng rng(plan.cfg.seed, kOrganicBlock, 500000 + static_cast<std::uint64_t>(block));
  for (const auto& s : sides) {
    if (!rng.chance(0.7f)) continue;
    const Vector2f a(s[0], s[1]), b(s[2], s[3]);
    const Vector2f m = a + (b - a) * rng.uniform(0.3f, 0.7f);
    // From the block's centre to the sidewalk's inner edge.
    const Vector2f towards = (m - c).normalized();
    const float d = (m - c).norm() - 0.5f * s[4] - plan.cfg.sidewalk_width_m + 0.5f;
    if (d > 5.0f) plan.footpaths.emplace_back(c, c + towards * d);
  }
}

void plan_buildings(Plan& plan, int block) {
  const SceneGeneratorConfig& cfg = plan.cfg;
  Rng rng(cfg.seed, kOrganicBuilding, static_cast<std::uint64_t>(block));
  for (const auto& s : plan.street_sides(block)) {
    const Vector2f a(s[0], s[1]), b(s[2], s[3]);
    const float len = (b - a).norm();
    const Vector2f u = (b - a) / len;
    for (float t = rng.uniform(0.0f, 3.0f); t < len - 4.0f;) {
      Plan::Building bd;
      bd.r.u = u;
      bd.r.v = left_of(u);
      bd.r.length = snap(std::min(rng.uniform(9.0f, 22.0f), std::max(8.0f, len - t + 2.0f)));
      bd.r.depth = snap(rng.uniform(8.0f, 15.0f));
      bd.r.origin =
          a + u * t + bd.r.v * (0.5f * s[4] + cfg.sidewalk_width_m + rng.uniform(1.0f, 3.0f));
      const float hu = rng.uniform();
      bd.style = rng.below(3);
      bd.roof = rng.below(3);
      if (plan.fits(bd.r, block, 0.8f)) {
        float lo = kInf, hi = -kInf;
        for (int j = 0; j <= 2; ++j) {
          for (int i = 0; i <= 2; ++i) {
            const float z = plan.terrain.height(
                Vector2f(bd.r.origin + bd.r.u * (0.5f * static_cast<float>(i) * bd.r.length) +
                         bd.r.v * (0.5f * static_cast<float>(j) * bd.r.depth)));
            lo = std::min(lo, z);
            hi = std::max(hi, z);
          }
        }
        bd.base_z = cfg.kerb_height_m + lo;
        bd.top_z = cfg.kerb_height_m + hi +
                   snap(cfg.building_min_height_m +
                        (cfg.building_max_height_m - cfg.building_min_height_m) * hu * hu);
        plan.buildings.push_back(bd);
        t += bd.r.length + rng.uniform(2.0f, 6.0f);
      } else {
        t += 3.0f;
      }
    }
  }
}

void build_buildings(Builder& mb, const Plan& plan) {
  for (const Plan::Building& b : plan.buildings) {
    const auto c = b.r.corners();
    for (std::size_t k = 0; k < 4; ++k)
      facade(mb, b.style, b.base_z, c[k], c[(k + 1) % 4], b.base_z,
             b.top_z);  // counter-clockwise: outside to the right
    std::array<Vector3f, 4> top;
    for (std::size_t k = 0; k < 4; ++k) top[k] = Vector3f(c[k].x(), c[k].y(), b.top_z);
    mb.quad(top[0], top[1], top[2], top[3],
            mb.material(kRoofMaterials[static_cast<std::size_t>(b.roof)]));
  }
}

}  // namespace sim::gen::organic

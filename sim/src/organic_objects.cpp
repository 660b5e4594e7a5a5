// The organic layout's vegetation (street trees in the sidewalks, trees and shrubs on lawns and
// plazas) and placed objects (vehicles at the road edges and in the parking lots' bays,
// containers on the built blocks' open ground).

#include <algorithm>
#include <array>
#include <cmath>
#include <numeric>
#include <string>
#include <string_view>

#include "organic_site.hpp"

namespace sim::gen::organic {

void plan_vegetation(const Plan& plan, std::vector<Tree>& trees, std::vector<Shrub>& shrubs) {
  const SceneGeneratorConfig& cfg = plan.cfg;
  const float sw = cfg.sidewalk_width_m;
  auto near_junction = [&](const Vector2f& p, float r) {
    return std::any_of(plan.junctions.begin(), plan.junctions.end(),
                       [&](const Vector2f& j) { return (j - p).norm() < r; });
  };
  // Street trees: both sides of every piece, in its sidewalk.
  for (std::size_t k = 0; k < plan.net.pieces.size(); ++k) {
    const Vector2f a = plan.net.a(k), b = plan.net.b(k);
    const float len = (b - a).norm();
    if (len < 1.0f) continue;
    const Vector2f u = (b - a) / len;
    const float off = 0.5f * plan.net.width[k] + std::min(1.2f, 0.5f * sw);
    for (const float side : {-1.0f, 1.0f}) {
      Rng rng(cfg.seed, kOrganicTree, 2 * k + (side > 0 ? 1 : 0));
      for (float t = rng.uniform(0.3f, 1.0f) * cfg.street_tree_spacing_m; t < len;
           t += cfg.street_tree_spacing_m * rng.uniform(0.85f, 1.15f)) {
        const Vector2f p = a + u * t + left_of(u) * (side * off);
        if (rng.chance(0.15f) || p.minCoeff() < 1.5f || p.maxCoeff() > cfg.size_m - 1.5f) continue;
        if (plan.road(p) < 0.6f || plan.paved(p) > -0.3f ||
            near_junction(p, 0.5f * cfg.road_width_m + sw + 6.0f))
          continue;
        const float room = plan.building_clearance(p) - 0.3f;
        if (room < 1.5f || !std::none_of(trees.begin(), trees.end(),
                                         [&](const Tree& q) { return (q.p - p).norm() < 6.0f; }))
          continue;
        trees.push_back(make_tree(cfg, p, trees.size(), room));
      }
    }
  }
  // Lawns (parks, lawn blocks) and plazas.
  for (std::size_t k = 0; k < plan.blocks.size(); ++k) {
    const SiteBlock& blk = plan.blocks[k];
    const bool plaza = blk.kind == SiteBlock::Kind::kPlaza;
    if (!plaza && blk.kind != SiteBlock::Kind::kPark && !plan.block_lawn[k]) continue;
    Box2 box;
    for (const Vector2f& p : blk.polygon_m) box.extend(p);
    const float ha = polygon_area(blk.polygon_m) / 10000.0f;
    Rng rng(cfg.seed, kOrganicTree, 1000000 + k);
    const int num_trees =
        static_cast<int>(std::round(ha * cfg.lawn_tree_density_per_ha * (plaza ? 0.5f : 1.0f)));
    for (int n = 0, tries = 0; n < num_trees && tries < 30 * num_trees; ++tries) {
      const Vector2f p = uniform_point(rng, box);
      Tree t = make_tree(cfg, p, 100000 + trees.size(), 3.5f);
      if (!inside_polygon(blk.polygon_m, p) || plan.paved(p) < 1.5f || plan.road(p) < 2.0f ||
          plan.footpath_distance(p) < 2.0f)
        continue;
      if (plan.building_clearance(p) < t.canopy_radius_m + 0.5f ||
          !free_of_trees(p, t.canopy_radius_m, trees, 0.8f))
        continue;
      trees.push_back(t);
      ++n;
    }
    if (plaza) continue;
    const int num_shrubs = static_cast<int>(std::round(ha * cfg.shrub_density_per_ha));
    for (int n = 0, tries = 0; n < num_shrubs && tries < 30 * num_shrubs; ++tries) {
      const Shrub s = draw_shrub(rng, box);
      const Vector2f& p = s.p;
      const float r = s.radii.x();
      if (!inside_polygon(blk.polygon_m, p) || plan.paved(p) < r + 0.5f ||
          plan.road(p) < r + 1.0f || plan.footpath_distance(p) < r + 1.0f)
        continue;
      if (plan.building_clearance(p) < r + 0.3f || near_a_trunk(p, r, trees)) continue;
      shrubs.push_back(s);
      ++n;
    }
  }
}

void place_objects(const Plan& plan, const std::vector<Tree>& trees,
                   const std::vector<Shrub>& shrubs, Scene& scene) {
  const SceneGeneratorConfig& cfg = plan.cfg;
  int cars = 0, vans = 0;
  // At the right-hand road edge of the streets (not lanes), clear of junctions, wholly on the road.
  struct Slot {
    Vector2f p, dir;
  };
  std::vector<Slot> slots;
  for (std::size_t k = 0; k < plan.net.pieces.size(); ++k) {
    if (plan.net.width[k] < cfg.road_width_m - 0.01f) continue;
    const Vector2f a = plan.net.a(k), b = plan.net.b(k);
    const float len = (b - a).norm();
    const Vector2f u = (b - a) / len;
    for (const float dir : {1.0f, -1.0f}) {
      const Vector2f right = left_of(u) * -dir;
      for (float t = 3.5f; t + 3.5f <= len; t += 7.0f) {
        const Vector2f p = a + u * t + right * (0.5f * plan.net.width[k] - 1.0f - 0.25f);
        bool ok = p.minCoeff() > 4.0f && p.maxCoeff() < cfg.size_m - 4.0f;
        for (const float s : {-2.7f, 2.7f}) {
          for (const float l : {-1.0f, 1.0f}) ok = ok && plan.road(p + u * s + right * l) < -0.1f;
        }
        ok = ok &&
             std::none_of(plan.junctions.begin(), plan.junctions.end(), [&](const Vector2f& j) {
               return (j - p).norm() <
                      0.5f * plan.net.width[k] + cfg.road_width_m + cfg.sidewalk_width_m + 1.0f;
             });
        ok = ok && std::none_of(plan.lots.begin(), plan.lots.end(),
                                [&](const Rect& r) { return r.sdf(p) < 3.0f; });
        ok = ok && std::none_of(plan.net.circles.begin(), plan.net.circles.end(),
                                [&](const Vector2f& c) { return (c - p).norm() < 10.0f; });
        if (ok) slots.push_back({p, u * dir});
      }
    }
  }
  std::vector<Vector2f> taken;
  for (const std::size_t i : shuffled_indices(slots.size(), Rng(cfg.seed, kVehicleSlot))) {
    if (static_cast<int>(taken.size()) >= cfg.num_vehicles) break;
    if (std::any_of(taken.begin(), taken.end(),
                    [&](const Vector2f& q) { return (q - slots[i].p).norm() < 6.5f; }))
      continue;
    taken.push_back(slots[i].p);
    scene.objects.push_back(vehicle(cfg, taken.size(), slots[i].p, slots[i].dir, cars, vans, true));
  }
  // In the parking lots' bays, nose in.
  for (std::size_t k = 0; k < plan.lots.size(); ++k) {
    const Rect& r = plan.lots[k];
    Rng bay(cfg.seed, kOrganicParking, k);
    const int bays = static_cast<int>(std::lround(r.length / 2.5f));
    for (const float row : {2.5f, r.depth - 2.5f}) {
      if (row > 3.0f && r.depth < 12.0f) continue;
      for (int b = 0; b < bays; ++b) {
        if (!bay.chance(0.6f)) continue;
        const Vector2f p = r.origin + r.u * (2.5f * (static_cast<float>(b) + 0.5f)) + r.v * row;
        scene.objects.push_back(
            vehicle(cfg, 100000 + 64 * k + static_cast<std::uint64_t>(b) + (row > 3.0f ? 32u : 0u),
                    p, row > 3.0f ? r.v : Vector2f(-r.v), cars, vans, false));
      }
    }
  }
  // Containers on the open ground of built blocks, clear of everything.
  Rng crng(cfg.seed, kContainer);
  std::vector<Vector2f> placed;
  const float radius = 3.3f;
  for (int tries = 0; static_cast<int>(placed.size()) < cfg.num_containers &&
                      tries < 400 * std::max(1, cfg.num_containers);
       ++tries) {
    const Vector2f p(crng.uniform(radius, cfg.size_m - radius),
                     crng.uniform(radius, cfg.size_m - radius));
    const float yaw = crng.uniform(0.0f, kPiF);
    const int paint = crng.below(3);
    const int b = plan.block_at(p);
    if (b < 0 || plan.blocks[static_cast<std::size_t>(b)].kind != SiteBlock::Kind::kBuilt) continue;
    if (plan.paved(p) < radius + 0.5f || plan.road(p) < radius + 1.0f ||
        plan.building_clearance(p) < radius + 0.5f)
      continue;
    if (!clear_of_vegetation(p, radius, trees, shrubs) ||
        std::any_of(placed.begin(), placed.end(),
                    [&](const Vector2f& q) { return (q - p).norm() < 2.0f * radius + 1.0f; })) {
      continue;
    }
    placed.push_back(p);
    scene.objects.push_back(container(placed.size() - 1, paint, p, yaw));
  }
}

}  // namespace sim::gen::organic

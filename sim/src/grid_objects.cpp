// The grid layout's placed objects: vehicles parked at the road edges, containers inside blocks.

#include <algorithm>
#include <array>
#include <cmath>
#include <string>
#include <string_view>

#include "grid_site.hpp"

namespace sim::gen::grid {
namespace {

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

}  // namespace

void place_vehicles(const SceneGeneratorConfig& cfg, const StreetNetwork& streets, Scene& scene) {
  std::vector<Slot> slots = parking_slots(cfg, streets);
  std::vector<std::size_t> order = shuffled_indices(slots.size(), Rng(cfg.seed, kVehicleSlot));
  order.resize(std::min(order.size(), static_cast<std::size_t>(cfg.num_vehicles)));
  std::sort(order.begin(), order.end());
  int cars = 0, vans = 0;
  for (std::size_t k = 0; k < order.size(); ++k) {
    const Slot& s = slots[order[k]];
    SceneObject o = vehicle(cfg, k, s.p, s.dir, cars, vans, true);
    const float half_width = is_van(o) ? 1.0f : 0.9f;
    const Vector2f right(s.dir.y(), -s.dir.x());
    o.position_m = s.p + right * (0.5f * cfg.road_width_m - half_width - 0.25f);
    scene.objects.push_back(o);
  }
}

// Containers on open ground inside blocks of buildings (parks as a fallback), clear of
// buildings, trees and shrubs.
void place_containers(const SceneGeneratorConfig& cfg, const std::vector<Block>& blocks,
                      const Buildings& bs, const std::vector<Tree>& trees,
                      const std::vector<Shrub>& shrubs, Scene& scene) {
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
    const Vector2f p = uniform_point(rng, area);
    const float yaw = rng.chance(0.5f) ? 0.0f : 0.5f * kPiF;
    const int paint = rng.below(3);
    const bool blocked = clearance(p, bs) < r + 0.5f || !clear_of_vegetation(p, r, trees, shrubs) ||
                         std::any_of(placed.begin(), placed.end(), [&](const auto& c) {
                           return (c.first - p).norm() < 2.0f * r + 1.0f;
                         });
    if (blocked) continue;
    placed.emplace_back(p, r);
    scene.objects.push_back(container(placed.size() - 1, paint, p, yaw));
  }
}

}  // namespace sim::gen::grid

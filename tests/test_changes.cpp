// Structural changes between the flight (T0) and the mission (T1): what changed is recorded,
// appears in the mission's LiDAR and not in the flight's DEM.
#include <algorithm>
#include <catch2/catch.hpp>
#include <cmath>

#include "sim/aerial.hpp"
#include "sim/changes.hpp"
#include "sim/raycaster.hpp"
#include "sim/scene_generator.hpp"

namespace {

sim::GeneratedSite small_site() {
  sim::SceneGeneratorConfig c;
  c.seed = 4;
  c.size_m = 90.0f;
  c.num_vehicles = 8;
  c.num_containers = 2;
  return sim::generate_scene(c);
}

const sim::SceneObject* find(const sim::Scene& s, const std::string& id) {
  for (const auto& o : s.objects)
    if (o.id == id) return &o;
  return nullptr;
}

}  // namespace

TEST_CASE("random moves, removals and additions are recorded and seeded") {
  const sim::GeneratedSite site = small_site();
  sim::StructuralChangeConfig c;
  c.move_count = 3;
  c.move_distance_m = 5.0f;
  c.remove_count = 2;
  c.add_count = 4;
  c.seed = 9;
  const sim::ChangedScene a = sim::apply_structural_changes(site.scene, c, &site.streets);
  const sim::ChangedScene b = sim::apply_structural_changes(site.scene, c, &site.streets);
  REQUIRE(a.changes.size() == 9);
  CHECK(a.scene.objects.size() == site.scene.objects.size() - 2 + 4);
  int moved = 0, removed = 0, added = 0;
  for (std::size_t k = 0; k < a.changes.size(); ++k) {
    const sim::SceneChange& ch = a.changes[k];
    CHECK(ch.id == b.changes[k].id);  // seeded
    CHECK(ch.to_m == b.changes[k].to_m);
    switch (ch.kind) {
      case sim::SceneChange::Kind::kMoved: {
        ++moved;
        CHECK((ch.to_m - ch.from_m).norm() == Approx(5.0f));
        const sim::SceneObject* o = find(a.scene, ch.id);
        REQUIRE(o);
        CHECK(o->position_m == ch.to_m);
        break;
      }
      case sim::SceneChange::Kind::kRemoved:
        ++removed;
        CHECK(find(a.scene, ch.id) == nullptr);
        CHECK(find(site.scene, ch.id) != nullptr);
        break;
      case sim::SceneChange::Kind::kAdded:
        ++added;
        REQUIRE(find(a.scene, ch.id));
        CHECK_FALSE(
            sim::is_drivable(site.streets, ch.to_m, -1.0f));  // new obstacles stay off the road
        break;
    }
  }
  CHECK(moved == 3);
  CHECK(removed == 2);
  CHECK(added == 4);
  // Every change concerns a different object, even when many moves are asked of few objects.
  c.move_count = static_cast<int>(site.scene.objects.size()) - c.remove_count;
  const sim::ChangedScene many = sim::apply_structural_changes(site.scene, c, &site.streets);
  std::vector<std::string> ids;
  for (const sim::SceneChange& ch : many.changes) ids.push_back(ch.id);
  std::sort(ids.begin(), ids.end());
  CHECK(std::adjacent_find(ids.begin(), ids.end()) == ids.end());
  c.move_count += 1;
  CHECK_THROWS_AS(sim::apply_structural_changes(site.scene, c, &site.streets),
                  std::invalid_argument);
  c.move_count = 3;
  c.seed = 10;
  CHECK(sim::apply_structural_changes(site.scene, c, &site.streets).changes[0].id !=
        a.changes[0].id);
  const std::string yaml = sim::changes_to_yaml(a.changes, "");
  CHECK(yaml.find("kind: removed") != std::string::npos);
  CHECK(yaml.find("new_obstacle_0") != std::string::npos);
}

TEST_CASE("bad change requests are rejected with the offending id") {
  const sim::GeneratedSite site = small_site();
  sim::StructuralChangeConfig c;
  c.remove_ids = {"no_such_car"};
  CHECK_THROWS_WITH(sim::apply_structural_changes(site.scene, c, &site.streets),
                    Catch::Contains("no_such_car"));
  c = {};
  c.remove_count = 1000;
  CHECK_THROWS(sim::apply_structural_changes(site.scene, c, &site.streets));
  c = {};
  c.move_count = -1;
  CHECK_FALSE(c.IsValid(nullptr));
}

TEST_CASE("an added obstacle appears in the mission's LiDAR geometry and not in the flight's DEM") {
  const sim::GeneratedSite site = small_site();
  // A container on the sidewalk, 6 m from a street node's centre line (roads are 8 m wide).
  const Eigen::Vector2f node =
      site.streets.nodes_m[static_cast<std::size_t>(site.streets.edges[0].first)];
  const Eigen::Vector2f other =
      site.streets.nodes_m[static_cast<std::size_t>(site.streets.edges[0].second)];
  const Eigen::Vector2f along = (other - node).normalized();
  const Eigen::Vector2f side(-along.y(), along.x());
  const Eigen::Vector2f street_point = node + 12.0f * along;
  sim::SceneObject box;
  box.id = "test_container";
  box.mesh = "container_blue";
  box.position_m = street_point + 6.5f * side;
  box.yaw_rad = std::atan2(along.y(), along.x());
  sim::StructuralChangeConfig c;
  c.add_objects = {box};
  const sim::ChangedScene mission = sim::apply_structural_changes(site.scene, c, &site.streets);

  // The mission's LiDAR geometry has the container there, the flight's does not (a ray from 3 m
  // above the container's centre, straight down).
  const sim::FlatScene mission_flat = sim::flatten(mission.scene);
  const sim::Raycaster mission_rays(mission_flat);
  const sim::Raycaster flight_rays(sim::flatten(site.scene));
  const Eigen::Vector3f above(box.position_m.x(), box.position_m.y(), 3.0f),
      down(0.0f, 0.0f, -1.0f);
  const auto hit = mission_rays.intersect(above, down, 10.0f);
  REQUIRE(hit);
  CHECK(mission_rays.triangle_instance(hit->triangle) ==
        mission.scene.objects.size());  // the added, last object
  CHECK(mission_rays.triangle_class(hit->triangle) == sim::SemanticClass::kObstacle);
  const auto flight_hit = flight_rays.intersect(above, down, 10.0f);
  REQUIRE(flight_hit);
  CHECK(flight_hit->range_m > 2.8f);  // the ground (z <= 0.12)

  // The flight's DEM (rendered from the scene before the change) has ground there.
  sim::DemConfig exact;
  exact.photogrammetric = false;
  const sim::AerialProducts flight = sim::render_aerial(sim::flatten(site.scene), {}, 0.5, exact);
  const sim::AerialProducts after = sim::render_aerial(mission_flat, {}, 0.5, exact);
  const int col = static_cast<int>((box.position_m.x() - flight.grid.origin_x_m) / 0.5);
  const int row = static_cast<int>((flight.grid.origin_y_m - box.position_m.y()) / 0.5);
  CHECK(flight.dem_m.at<float>(row, col) < 0.5f);
  CHECK(after.dem_m.at<float>(row, col) > 1.5f);
  CHECK(after.labels.at<std::uint8_t>(row, col) ==
        static_cast<std::uint8_t>(sim::SemanticClass::kObstacle));
}

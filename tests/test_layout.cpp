// The organic layout and the terrain (sim/scene_generator.hpp, sim/terrain.hpp): measured
// properties of generated sites, the robot's attitude on an analytic slope, the DEM's relief,
// and the grid layout unchanged.
#include <unistd.h>

#include <Eigen/Geometry>
#include <catch2/catch.hpp>
#include <cmath>
#include <cstring>
#include <filesystem>
#include <map>
#include <set>

#include "sim/aerial.hpp"
#include "sim/raycaster.hpp"
#include "sim/scene_generator.hpp"
#include "sim/scene_io.hpp"
#include "sim/terrain.hpp"
#include "sim/trajectory.hpp"
#include "ugvreg/constants.hpp"

namespace fs = std::filesystem;
using Eigen::Vector2d;
using Eigen::Vector2f;
using Eigen::Vector3f;

namespace {

sim::SceneGeneratorConfig organic(std::uint64_t seed, float max_grade) {
  sim::SceneGeneratorConfig c;
  c.seed = seed;
  c.size_m = 220.0f;
  c.layout = sim::SiteLayout::kOrganic;
  c.max_grade = max_grade;
  return c;
}

// Share of the street length whose bearing is within 5 degrees of a multiple of 90 degrees.
double axis_aligned_share(const sim::StreetNetwork& s) {
  double aligned = 0.0, total = 0.0;
  for (const auto& [a, b] : s.edges) {
    const Vector2f d =
        s.nodes_m[static_cast<std::size_t>(b)] - s.nodes_m[static_cast<std::size_t>(a)];
    const double bearing = std::fmod(ugvreg::rad_to_deg(std::atan2(d.y(), d.x())) + 360.0, 90.0);
    total += d.norm();
    if (bearing < 5.0 || bearing > 85.0) aligned += d.norm();
  }
  return aligned / total;
}

// The first surface under (x, y) from 100 m above.
std::optional<std::pair<float, sim::SemanticClass>> surface(const sim::Raycaster& rc,
                                                            const sim::FlatScene& f,
                                                            const Vector2f& p) {
  const auto hit =
      rc.intersect(Vector3f(p.x(), p.y(), 100.0f), Vector3f(0.0f, 0.0f, -1.0f), 300.0f);
  if (!hit) return std::nullopt;
  return std::make_pair(100.0f - hit->range_m, f.triangle_class[hit->triangle]);
}

std::uint64_t fnv(std::uint64_t h, const void* data, std::size_t n) {
  const auto* p = static_cast<const unsigned char*>(data);
  for (std::size_t i = 0; i < n; ++i) h = (h ^ p[i]) * 1099511628211ull;
  return h;
}

}  // namespace

TEST_CASE("an organic site has non-axis-aligned streets and irregular blocks") {
  const sim::GeneratedSite site = sim::generate_scene(organic(21, 0.0f));
  const sim::GeneratedSite grid = sim::generate_scene(sim::SceneGeneratorConfig{});
  // Street bearings: a grid is all axis-aligned, the organic network mostly not.
  CHECK(axis_aligned_share(grid.streets) > 0.99);
  CHECK(axis_aligned_share(site.streets) < 0.3);
  // Blocks: many with a corner far from 90 degrees or more than four corners.
  REQUIRE(site.blocks.size() >= 8);
  int irregular = 0;
  std::set<sim::SiteBlock::Kind> kinds;
  for (const sim::SiteBlock& b : site.blocks) {
    kinds.insert(b.kind);
    bool odd_angle = false;
    const std::size_t n = b.polygon_m.size();
    for (std::size_t i = 0; i < n; ++i) {
      const Vector2f u = (b.polygon_m[(i + 1) % n] - b.polygon_m[i]).normalized();
      const Vector2f v = (b.polygon_m[(i + n - 1) % n] - b.polygon_m[i]).normalized();
      const double angle =
          ugvreg::rad_to_deg(std::acos(std::clamp(static_cast<double>(u.dot(v)), -1.0, 1.0)));
      odd_angle |= std::abs(angle - 90.0) > 10.0 && std::abs(angle - 180.0) > 10.0;
    }
    if (odd_angle || n > 4) ++irregular;
  }
  CHECK(irregular >= static_cast<int>(site.blocks.size()) / 2);
  CHECK(kinds.size() == 4);  // built, park, plaza, parking
  // Junctions of three (T, Y) and dead ends inside the site (cul-de-sacs); several widths.
  std::vector<int> degree(site.streets.nodes_m.size(), 0);
  for (const auto& [a, b] : site.streets.edges) {
    ++degree[static_cast<std::size_t>(a)];
    ++degree[static_cast<std::size_t>(b)];
  }
  int threes = 0, inner_dead_ends = 0;
  for (std::size_t v = 0; v < degree.size(); ++v) {
    const Vector2f& p = site.streets.nodes_m[v];
    threes += degree[v] == 3;
    inner_dead_ends += degree[v] == 1 && p.minCoeff() > 10.0f && p.maxCoeff() < 210.0f;
  }
  CHECK(threes >= 3);
  CHECK(inner_dead_ends >= 1);
  std::set<int> widths;
  for (std::size_t k = 0; k < site.streets.edges.size(); ++k)
    widths.insert(static_cast<int>(std::lround(10.0f * site.streets.width_of(k))));
  CHECK(widths.size() >= 3);
  // Parking lots have painted bays and cars standing in them (off the streets).
  const auto& mats = site.scene.static_mesh.materials;
  CHECK(std::any_of(mats.begin(), mats.end(),
                    [](const sim::Material& m) { return m.name == "road_marking_white"; }));
  int off_street_cars = 0;
  for (const sim::SceneObject& o : site.scene.objects) {
    off_street_cars += o.id.rfind("car_", 0) == 0 &&
                       sim::distance_to_centre_line(site.streets, o.position_m) > 12.0f;
  }
  CHECK(off_street_cars >= 4);
}

TEST_CASE(
    "organic streets are road on the terrain, the ground covers the site, routes stay on the "
    "streets") {
  const sim::GeneratedSite site = sim::generate_scene(organic(21, 0.08f));
  REQUIRE_FALSE(site.scene.terrain.flat());
  const sim::FlatScene flat = sim::flatten(site.scene);
  const sim::Raycaster rc(flat);
  // Every node of the route graph lies on road at the terrain's height.
  for (std::size_t v = 0; v < site.streets.nodes_m.size(); v += 3) {
    const Vector2f p = site.streets.nodes_m[v];
    const auto s = surface(rc, flat, p);
    REQUIRE(s);
    if (s->second == sim::SemanticClass::kTreeCanopy || s->second == sim::SemanticClass::kVehicle)
      continue;  // seen from above
    CHECK(s->second == sim::SemanticClass::kRoad);
    CHECK(s->first == Approx(site.scene.terrain.height(p)).margin(0.01));
  }
  // The ground: a vertical ray anywhere hits something, and an upward ray from below the
  // terrain meets the ground first (no holes).
  for (int i = 0; i < 400; ++i) {
    const Vector2f p(0.3f + 10.9f * static_cast<float>(i % 20),
                     0.4f + 10.9f * static_cast<float>(i / 20));
    const float h = site.scene.terrain.height(p);
    const auto up =
        rc.intersect(Vector3f(p.x(), p.y(), h - 0.5f), Vector3f(0.0f, 0.0f, 1.0f), 1.0f);
    REQUIRE(up);
    const sim::SemanticClass c = flat.triangle_class[up->triangle];
    CHECK((c == sim::SemanticClass::kRoad || c == sim::SemanticClass::kSidewalk ||
           c == sim::SemanticClass::kGrass || c == sim::SemanticClass::kBuilding));
  }
  // A random walk over the graph is drivable all along.
  const auto route = sim::random_street_route(site.streets.nodes_m, site.streets.edges, 400.0, 5);
  for (std::size_t i = 0; i + 1 < route.size(); ++i) {
    for (double t = 0.0; t < 1.0; t += 0.25) {
      const Vector2d p = route[i] + t * (route[i + 1] - route[i]);
      CHECK(sim::is_drivable(site.streets, p.cast<float>(), 0.5f));
    }
  }
  // Buildings stand on a level base at the lowest ground point: at every corner the wall reaches
  // down to the raised ground or below it (a foundation on the uphill side), never floats.
  std::map<std::pair<long, long>, float> bottom;
  for (std::size_t t = 0; t < flat.triangles.size(); ++t) {
    if (flat.triangle_class[t] != sim::SemanticClass::kBuilding) continue;
    for (int k = 0; k < 3; ++k) {
      const Vector3f& v = flat.vertices[static_cast<std::size_t>(flat.triangles[t][k])];
      const std::pair<long, long> key(std::lround(v.x() * 100.0f), std::lround(v.y() * 100.0f));
      const auto it = bottom.find(key);
      if (it == bottom.end() || v.z() < it->second) bottom[key] = v.z();
    }
  }
  int below = 0;
  for (const auto& [key, z] : bottom) {
    const float ground = site.scene.terrain.height(
        Vector2f(0.01f * static_cast<float>(key.first), 0.01f * static_cast<float>(key.second)));
    CHECK(z <= ground + 0.12f + 0.01f);
    below += z < ground - 0.05f;
  }
  CHECK(bottom.size() > 100);
  CHECK(below > 20);  // foundations under the uphill side
}

TEST_CASE("the grid layout on relief: roads on the terrain, a kerb above it off the road") {
  sim::SceneGeneratorConfig c;
  c.seed = 7;
  c.size_m = 140.0f;
  c.max_grade = 0.08f;
  const sim::GeneratedSite site = sim::generate_scene(c);
  REQUIRE_FALSE(site.scene.terrain.flat());
  const sim::FlatScene flat = sim::flatten(site.scene);
  const sim::Raycaster rc(flat);
  int roads = 0, raised = 0;
  for (int i = 0; i < 900; ++i) {
    const Vector2f p(0.7f + 4.6f * static_cast<float>(i % 30),
                     0.9f + 4.6f * static_cast<float>(i / 30));
    const auto s = surface(rc, flat, p);
    REQUIRE(s);
    const float h = site.scene.terrain.height(p);
    if (s->second == sim::SemanticClass::kRoad) {
      ++roads;
      CHECK(s->first == Approx(h).margin(0.01));
    } else if (s->second == sim::SemanticClass::kSidewalk ||
               s->second == sim::SemanticClass::kGrass) {
      ++raised;
      CHECK(s->first == Approx(h + c.kerb_height_m).margin(0.01));
    }
  }
  CHECK(roads > 50);
  CHECK(raised > 200);
}

TEST_CASE("the base's pitch and roll are the terrain's gradient along and across the heading") {
  sim::Terrain t;
  t.waves.push_back({2.0, Vector2d(ugvreg::kTwoPi / 150.0, 0.0), 0.3});
  t.waves.push_back({1.0, Vector2d(0.0, ugvreg::kTwoPi / 90.0), 1.1});
  for (const Vector2d& p : {Vector2d(10.0, 20.0), Vector2d(-40.0, 75.0), Vector2d(130.0, 5.0)}) {
    // The gradient is the height's derivative.
    const double e = 1e-4;
    const Vector2d g = t.gradient(p);
    CHECK(g.x() ==
          Approx((t.height(Vector2d(p + Vector2d(e, 0))) - t.height(Vector2d(p - Vector2d(e, 0)))) /
                 (2 * e))
              .margin(1e-7));
    CHECK(g.y() ==
          Approx((t.height(Vector2d(p + Vector2d(0, e))) - t.height(Vector2d(p - Vector2d(0, e)))) /
                 (2 * e))
              .margin(1e-7));
    for (const double yaw : {0.0, 0.7, 2.5, -1.9}) {
      const Eigen::Isometry3d T = sim::to_isometry3(sim::Pose2{p, yaw}, t.height(p), g);
      const Eigen::Vector2d u(std::cos(yaw), std::sin(yaw)), v(-u.y(), u.x());
      const Eigen::Vector3d zyx =
          T.linear().eulerAngles(2, 1, 0);  // yaw, pitch, roll (up to the equivalent branch)
      const Eigen::Matrix3d R =
          Eigen::AngleAxisd(yaw, Eigen::Vector3d::UnitZ()).toRotationMatrix() *
          Eigen::AngleAxisd(-std::atan(g.dot(u)), Eigen::Vector3d::UnitY()).toRotationMatrix() *
          Eigen::AngleAxisd(std::atan(g.dot(v) * std::cos(std::atan(g.dot(u)))),
                            Eigen::Vector3d::UnitX())
              .toRotationMatrix();
      CHECK((T.linear() - R).norm() < 1e-9);
      (void)zyx;
      // Forward climbs the slope along the heading; the up axis is the surface normal.
      const Eigen::Vector3d x = T.linear().col(0), z = T.linear().col(2);
      CHECK(x.z() / x.head<2>().norm() == Approx(g.dot(u)).margin(1e-12));
      CHECK((z - Eigen::Vector3d(-g.x(), -g.y(), 1.0).normalized()).norm() < 1e-12);
      CHECK(std::abs(std::atan2(x.y(), x.x()) - std::remainder(yaw, ugvreg::kTwoPi)) < 1e-9);
      CHECK(T.translation().z() == Approx(t.height(p)));
    }
  }
  // Level ground: exactly the planar pose.
  const sim::Pose2 level{Vector2d(3.0, 4.0), 0.4};
  CHECK(sim::to_isometry3(level, 0.2, Vector2d::Zero()).matrix() ==
        sim::to_isometry3(level, 0.2).matrix());
  // make_terrain keeps its grade bound and is seeded.
  const sim::Terrain made = sim::make_terrain(3, 0.1, 200.0);
  CHECK(made.max_grade() == Approx(0.1));
  double steepest = 0.0;
  for (double x = 0.0; x <= 200.0; x += 5.0) {
    for (double y = 0.0; y <= 200.0; y += 5.0)
      steepest = std::max(steepest, made.gradient(Vector2d(x, y)).norm());
  }
  CHECK(steepest <= 0.1 + 1e-12);
  CHECK(steepest > 0.03);
  CHECK(sim::make_terrain(3, 0.0, 200.0).flat());
}

TEST_CASE("the DEM shows the relief between two road points") {
  sim::SceneGeneratorConfig c = organic(21, 0.08f);
  c.num_vehicles = 0;
  c.street_tree_spacing_m = 1000.0f;  // no street trees over the road points
  const sim::GeneratedSite site = sim::generate_scene(c);
  sim::DemConfig exact;
  exact.photogrammetric = false;
  const sim::AerialProducts aerial =
      sim::render_aerial(sim::flatten(site.scene), sim::Appearance{}, 0.5, exact, 1);
  auto dem_at = [&](const Vector2f& p) {
    const int col = static_cast<int>((p.x() - aerial.grid.origin_x_m) / aerial.grid.resolution_m);
    const int row = static_cast<int>((aerial.grid.origin_y_m - p.y()) / aerial.grid.resolution_m);
    return aerial.dem_m.at<float>(row, col);
  };
  // Road nodes far apart: the DEM's height difference is the terrain's.
  double largest = 0.0;
  int compared = 0;
  const auto& nodes = site.streets.nodes_m;
  for (std::size_t i = 0; i < nodes.size(); i += 5) {
    for (std::size_t j = i + 7; j < nodes.size(); j += 11) {
      const int ci = static_cast<int>(aerial.labels.at<std::uint8_t>(
          static_cast<int>((aerial.grid.origin_y_m - nodes[i].y()) / 0.5),
          static_cast<int>(nodes[i].x() / 0.5)));
      const int cj = static_cast<int>(aerial.labels.at<std::uint8_t>(
          static_cast<int>((aerial.grid.origin_y_m - nodes[j].y()) / 0.5),
          static_cast<int>(nodes[j].x() / 0.5)));
      if (ci != static_cast<int>(sim::SemanticClass::kRoad) ||
          cj != static_cast<int>(sim::SemanticClass::kRoad))
        continue;
      const double terrain =
          site.scene.terrain.height(nodes[i]) - site.scene.terrain.height(nodes[j]);
      CHECK(dem_at(nodes[i]) - dem_at(nodes[j]) == Approx(terrain).margin(0.06));
      largest = std::max(largest, std::abs(terrain));
      ++compared;
    }
  }
  CHECK(compared >= 10);
  CHECK(largest > 1.0);  // the relief is there to see
}

TEST_CASE(
    "the grid layout is unchanged: the same scene for the same seed as before terrain and "
    "layouts") {
  // The hash of the scenarios' default site (seed 7, 140 m) as generated before the organic
  // layout existed (commit d1247ba; the datasets of scenarios/default.yaml are byte-identical).
  sim::SceneGeneratorConfig c;
  c.seed = 7;
  c.size_m = 140.0f;
  c.num_vehicles = 20;
  c.num_containers = 3;
  const sim::GeneratedSite site = sim::generate_scene(c);
  CHECK(site.scene.terrain.flat());
  std::uint64_t h = 1469598103934665603ull;
  const sim::Mesh& m = site.scene.static_mesh;
  h = fnv(h, m.vertices.data(), m.vertices.size() * sizeof(Vector3f));
  h = fnv(h, m.triangles.data(), m.triangles.size() * sizeof(Eigen::Vector3i));
  h = fnv(h, m.triangle_material.data(), m.triangle_material.size() * sizeof(std::uint16_t));
  for (const sim::SceneObject& o : site.scene.objects) {
    h = fnv(h, o.id.data(), o.id.size());
    h = fnv(h, o.position_m.data(), sizeof(float) * 2);
    h = fnv(h, &o.yaw_rad, sizeof(float));
  }
  for (const Vector2f& p : site.streets.nodes_m) h = fnv(h, p.data(), sizeof(float) * 2);
  CHECK(h == 8838801875973359113ull);
}

TEST_CASE("a scene file keeps the terrain and the street widths") {
  sim::SceneGeneratorConfig c = organic(4, 0.05f);
  c.size_m = 120.0f;
  const sim::GeneratedSite site = sim::generate_scene(c);
  const fs::path dir = fs::temp_directory_path() / ("ugvreg_layout_" + std::to_string(::getpid()));
  sim::save_scene(site.scene, &site.streets, dir);
  const sim::Scene back = sim::load_scene(dir / "scene.yaml");
  const auto streets = sim::load_streets(dir / "scene.yaml");
  fs::remove_all(dir);
  REQUIRE(back.terrain.waves.size() == site.scene.terrain.waves.size());
  for (const Vector2d& p : {Vector2d(5.0, 7.0), Vector2d(100.0, 60.0)}) {
    CHECK(back.terrain.height(p) == Approx(site.scene.terrain.height(p)).margin(1e-9));
  }
  REQUIRE(streets);
  REQUIRE(streets->edge_width_m.size() == site.streets.edges.size());
  for (std::size_t k = 0; k < site.streets.edges.size(); ++k)
    CHECK(streets->width_of(k) == Approx(site.streets.width_of(k)).margin(1e-4));
  // Objects stand on the terrain in the flattened scene, loaded or generated.
  const sim::FlatScene a = sim::flatten(site.scene), b = sim::flatten(back);
  REQUIRE(a.vertices.size() == b.vertices.size());
  double worst = 0.0;
  for (std::size_t v = site.scene.static_mesh.vertices.size(); v < a.vertices.size(); ++v)
    worst = std::max(worst, static_cast<double>((a.vertices[v] - b.vertices[v]).norm()));
  CHECK(worst < 2e-3);
}

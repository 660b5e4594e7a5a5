// The procedural urban site (sim/scene_generator.hpp), checked with brute-force ray casts.
#include <unistd.h>

#include <Eigen/Geometry>
#include <algorithm>
#include <catch2/catch.hpp>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <limits>
#include <sstream>

#include "sim/scene_generator.hpp"
#include "sim/scene_io.hpp"
#include "ugvreg/check.hpp"

namespace fs = std::filesystem;
using Eigen::Vector2f;
using Eigen::Vector3d;
using Eigen::Vector3f;
using sim::SemanticClass;

namespace {

struct Hit {
  double t = -1.0;
  std::uint32_t triangle = 0;
};

// Möller–Trumbore in double precision, edges inclusive; t < 0 when missed.
double ray_triangle(const Vector3d& o, const Vector3d& d, const Vector3d& a, const Vector3d& b,
                    const Vector3d& c) {
  const Vector3d e1 = b - a, e2 = c - a, p = d.cross(e2);
  const double det = e1.dot(p);
  if (std::abs(det) < 1e-14) return -1.0;
  const Vector3d s = o - a;
  const double u = s.dot(p) / det;
  const Vector3d q = s.cross(e1);
  const double v = d.dot(q) / det;
  if (u < -1e-9 || v < -1e-9 || u + v > 1.0 + 1e-9) return -1.0;
  return e2.dot(q) / det;
}

Vector3d vtx(const sim::FlatScene& f, std::uint32_t t, int k) {
  return f.vertices[static_cast<std::size_t>(f.triangles[t][k])].cast<double>();
}

// The nearest hit of any ray, against every triangle (the reference, no acceleration).
Hit nearest_hit(const sim::FlatScene& f, const Vector3d& o, const Vector3d& d, double tmax) {
  Hit best;
  for (std::uint32_t t = 0; t < f.triangles.size(); ++t) {
    const double h = ray_triangle(o, d, vtx(f, t, 0), vtx(f, t, 1), vtx(f, t, 2));
    if (h > 1e-6 && h <= tmax && (best.t < 0.0 || h < best.t)) best = {h, t};
  }
  return best;
}

// Vertical rays through a 2 m bucket grid of triangles: all surfaces above a point (x, y).
class VerticalCaster {
 public:
  VerticalCaster(const sim::FlatScene& f, float size_m)
      : f_(f), n_(static_cast<int>(std::ceil(size_m / kCell)) + 1) {
    buckets_.resize(static_cast<std::size_t>(n_ * n_));
    for (std::uint32_t t = 0; t < f.triangles.size(); ++t) {
      Eigen::AlignedBox2d box;
      for (int k = 0; k < 3; ++k) box.extend(vtx(f, t, k).head<2>());
      for (int j = cell(box.min().y()); j <= cell(box.max().y()); ++j) {
        for (int i = cell(box.min().x()); i <= cell(box.max().x()); ++i)
          buckets_[static_cast<std::size_t>(j * n_ + i)].push_back(t);
      }
    }
  }
  // (z, triangle) of every surface over (x, y), lowest first.
  std::vector<std::pair<double, std::uint32_t>> surfaces(double x, double y) const {
    std::vector<std::pair<double, std::uint32_t>> out;
    const Vector3d o(x, y, 1000.0), d(0.0, 0.0, -1.0);
    for (const std::uint32_t t : buckets_[static_cast<std::size_t>(cell(y) * n_ + cell(x))]) {
      const double h = ray_triangle(o, d, vtx(f_, t, 0), vtx(f_, t, 1), vtx(f_, t, 2));
      if (h >= 0.0) out.emplace_back(1000.0 - h, t);
    }
    std::sort(out.begin(), out.end());
    return out;
  }

 private:
  static constexpr double kCell = 2.0;
  int cell(double v) const {
    return std::clamp(static_cast<int>(std::floor(v / kCell)), 0, n_ - 1);
  }
  const sim::FlatScene& f_;
  int n_;
  std::vector<std::vector<std::uint32_t>> buckets_;
};

std::string read_bytes(const fs::path& p) {
  std::ifstream in(p, std::ios::binary);
  std::ostringstream s;
  s << in.rdbuf();
  return s.str();
}

// The default site, generated once for the tests that only read it.
const sim::GeneratedSite& default_site() {
  static const sim::GeneratedSite site = sim::generate_scene();
  return site;
}
const sim::FlatScene& default_flat() {
  static const sim::FlatScene flat = sim::flatten(default_site().scene);
  return flat;
}
const VerticalCaster& default_caster() {
  static const VerticalCaster caster(default_flat(), sim::SceneGeneratorConfig{}.size_m);
  return caster;
}

// Smallest distance between segment p-q and the object's footprint (its mesh's xy box).
float distance_to_object(const sim::Scene& scene, const sim::SceneObject& o, const Vector2f& p,
                         const Vector2f& q) {
  Eigen::AlignedBox2f box;
  for (const Vector3f& v : scene.object_mesh(o.mesh).vertices) box.extend(v.head<2>());
  const Eigen::Rotation2Df R_object_world(-o.yaw_rad);
  float best = std::numeric_limits<float>::infinity();
  const int steps = static_cast<int>((q - p).norm() / 0.05f) + 1;
  for (int k = 0; k <= steps; ++k) {
    const Vector2f s_world = p + (q - p) * (static_cast<float>(k) / static_cast<float>(steps));
    const Vector2f s_object = R_object_world * (s_world - o.position_m);
    best = std::min(best, (s_object - s_object.cwiseMax(box.min()).cwiseMin(box.max())).norm());
  }
  return best;
}

}  // namespace

TEST_CASE("the default generator config is valid and bad ones are refused") {
  std::string why;
  CHECK(sim::SceneGeneratorConfig{}.IsValid(&why));
  sim::SceneGeneratorConfig c;
  c.size_m = std::numeric_limits<float>::quiet_NaN();
  CHECK_FALSE(c.IsValid(&why));
  CHECK(why.find("size_m") != std::string::npos);
  c = {};
  c.block_max_m = c.block_min_m - 1.0f;
  CHECK_FALSE(c.IsValid(&why));
  CHECK(why.find("block_max_m") != std::string::npos);
  c = {};
  c.canopy_segments = 2;
  CHECK_FALSE(c.IsValid(nullptr));
  CHECK_THROWS_AS(sim::generate_scene(c), ugvreg::ConfigError);
  CHECK_THROWS_WITH(sim::generate_scene(c),
                    Catch::Contains("SceneGeneratorConfig: canopy_segments must be in [6, 128]"));
}

TEST_CASE("distance_to_centre_line and is_drivable on a hand-made network") {
  sim::StreetNetwork net;
  net.road_width_m = 4.0f;
  net.nodes_m = {{0.0f, 0.0f}, {10.0f, 0.0f}, {10.0f, 10.0f}};
  net.edges = {{0, 1}, {1, 2}};
  CHECK(sim::distance_to_centre_line(net, {5.0f, 1.0f}) == Approx(1.0f));
  CHECK(sim::distance_to_centre_line(net, {12.0f, 5.0f}) == Approx(2.0f));
  CHECK(sim::distance_to_centre_line(net, {-3.0f, 4.0f}) == Approx(5.0f));
  CHECK(sim::is_drivable(net, {5.0f, 1.9f}));
  CHECK_FALSE(sim::is_drivable(net, {5.0f, 2.1f}));
  CHECK_FALSE(sim::is_drivable(net, {5.0f, 1.9f}, 0.5f));
  CHECK(std::isinf(sim::distance_to_centre_line(sim::StreetNetwork{}, {0.0f, 0.0f})));
}

TEST_CASE("same seed gives byte-identical files, another seed another site") {
  const fs::path dir =
      fs::temp_directory_path() / ("ugvreg_test_scene_generator_" + std::to_string(::getpid()));
  fs::remove_all(dir);
  const sim::GeneratedSite a = sim::generate_scene();
  const sim::GeneratedSite b = sim::generate_scene();
  sim::SceneGeneratorConfig other;
  other.seed = 2;
  const sim::GeneratedSite c = sim::generate_scene(other);
  sim::save_scene(a.scene, &a.streets, dir / "a");
  sim::save_scene(b.scene, &b.streets, dir / "b");
  sim::save_scene(c.scene, &c.streets, dir / "c");
  std::size_t files = 0;
  for (const auto& e : fs::recursive_directory_iterator(dir / "a")) {
    if (!e.is_regular_file()) continue;
    const fs::path rel = fs::relative(e.path(), dir / "a");
    INFO(rel.string());
    CHECK(read_bytes(e.path()) == read_bytes(dir / "b" / rel));
    ++files;
  }
  CHECK(files == 2 + 2 * a.scene.object_meshes.size() + 1);  // static.obj/.mtl, objects, scene.yaml
  CHECK(read_bytes(dir / "a" / "static.obj") != read_bytes(dir / "c" / "static.obj"));
  CHECK(read_bytes(dir / "a" / "scene.yaml") != read_bytes(dir / "c" / "scene.yaml"));
  // What was written loads back as the generated scene.
  const sim::Scene back = sim::load_scene(dir / "a" / "scene.yaml");
  CHECK(back.static_mesh.triangles == a.scene.static_mesh.triangles);
  CHECK(back.objects.size() == a.scene.objects.size());
  fs::remove_all(dir);
}

TEST_CASE("the default site is large enough and has every class") {
  const sim::FlatScene& flat = default_flat();
  CHECK(flat.triangles.size() >= 200000);
  std::vector<std::size_t> count(sim::kNumSemanticClasses, 0);
  for (const SemanticClass c : flat.triangle_class) ++count[static_cast<std::size_t>(c)];
  CHECK(count[0] == 0);  // nothing unlabeled
  for (int c = 1; c < sim::kNumSemanticClasses; ++c) {
    INFO(sim::class_info(static_cast<SemanticClass>(c)).name);
    CHECK(count[static_cast<std::size_t>(c)] > 0);
  }
  // Several material variants per class for colour variety, and everything inside the site.
  std::vector<int> variants(sim::kNumSemanticClasses, 0);
  for (const sim::Material& m : default_site().scene.static_mesh.materials)
    ++variants[static_cast<std::size_t>(m.semantic_class)];
  for (const SemanticClass c : {SemanticClass::kRoad, SemanticClass::kSidewalk,
                                SemanticClass::kGrass, SemanticClass::kBuilding}) {
    CHECK(variants[static_cast<std::size_t>(c)] >= 2);
  }
  Eigen::AlignedBox3f box;
  for (const Vector3f& v : flat.vertices) box.extend(v);
  CHECK(box.min().head<2>().minCoeff() >= 0.0f);
  CHECK(box.max().head<2>().maxCoeff() <= 200.0f);
  CHECK(box.min().z() == 0.0f);
  CHECK(box.max().z() <= 30.0f);
  const auto bad_index =
      std::count_if(flat.triangles.begin(), flat.triangles.end(), [&](const Eigen::Vector3i& t) {
        return t.minCoeff() < 0 || t.maxCoeff() >= static_cast<int>(flat.vertices.size());
      });
  CHECK(bad_index == 0);
}

TEST_CASE("the ground covers the whole site") {
  const VerticalCaster& caster = default_caster();
  const sim::FlatScene& flat = default_flat();
  int misses = 0, not_ground = 0;
  for (double y = 0.31; y < 200.0; y += 2.063) {
    for (double x = 0.17; x < 200.0; x += 2.063) {
      const auto s = caster.surfaces(x, y);
      if (s.empty()) {
        ++misses;
        continue;
      }
      const SemanticClass c = flat.triangle_class[s.front().second];
      const bool ground =
          c == SemanticClass::kRoad || c == SemanticClass::kSidewalk || c == SemanticClass::kGrass;
      not_ground +=
          ground && (s.front().first == 0.0 || std::abs(s.front().first - 0.12) < 1e-6) ? 0 : 1;
    }
  }
  CHECK(misses == 0);
  CHECK(not_ground == 0);
  // Straight down at the site's corners too.
  CHECK_FALSE(caster.surfaces(0.0, 0.0).empty());
  CHECK_FALSE(caster.surfaces(200.0, 200.0).empty());
}

TEST_CASE("street nodes lie on road, roads are clear, kerbs are raised") {
  const sim::GeneratedSite& site = default_site();
  const sim::FlatScene& flat = default_flat();
  const VerticalCaster& caster = default_caster();
  const sim::StreetNetwork& net = site.streets;
  REQUIRE(net.nodes_m.size() >= 4);
  REQUIRE(net.edges.size() >= 4);
  for (const Vector2f& p : net.nodes_m) {
    const auto s = caster.surfaces(p.x(), p.y());
    REQUIRE_FALSE(s.empty());
    CHECK(flat.triangle_class[s.front().second] == SemanticClass::kRoad);
    CHECK(s.front().first == 0.0);
    CHECK(sim::is_drivable(net, p));
  }
  const float half = 0.5f * net.road_width_m;
  for (const auto& [ia, ib] : net.edges) {
    const Vector2f a = net.nodes_m[static_cast<std::size_t>(ia)],
                   b = net.nodes_m[static_cast<std::size_t>(ib)];
    // Nothing stands on or hangs low over the centre line: the first surface under 2.5 m is road.
    for (float t = 0.0f; t <= 1.0f; t += 1.0f / 64.0f) {
      const Vector2f p = a + t * (b - a);
      const auto s = caster.surfaces(p.x(), p.y());
      const auto low =
          std::find_if(s.rbegin(), s.rend(), [](const auto& h) { return h.first <= 2.5; });
      REQUIRE(low != s.rend());
      CHECK(flat.triangle_class[low->second] == SemanticClass::kRoad);
      CHECK(low->first == 0.0);
    }
    // Over the whole road surface nothing static is below 2.5 m (canopies may overhang higher).
    const Vector2f across = Vector2f((b - a).y(), -(b - a).x()).normalized();
    int low_static = 0;
    for (float t = 0.0f; t <= 1.0f; t += 1.0f / 32.0f) {
      for (const float o : {-0.45f, -0.25f, 0.25f, 0.45f}) {
        const Vector2f p = a + t * (b - a) + o * net.road_width_m * across;
        for (const auto& h : caster.surfaces(p.x(), p.y())) {
          const std::uint16_t instance = flat.triangle_instance[h.second];
          low_static += instance == 0 && h.first > 0.0 && h.first <= 2.5 ? 1 : 0;
        }
      }
    }
    CHECK(low_static == 0);
    // Beside the road, at the middle of the segment, is the sidewalk on its 0.12 m kerb.
    const Vector2f mid = 0.5f * (a + b), side = Vector2f((b - a).y(), -(b - a).x()).normalized();
    for (const float sign : {-1.0f, 1.0f}) {
      const Vector2f p =
          mid + sign * (half + 0.5f * sim::SceneGeneratorConfig{}.sidewalk_width_m) * side;
      const auto s = caster.surfaces(p.x(), p.y());
      REQUIRE_FALSE(s.empty());
      CHECK(flat.triangle_class[s.front().second] == SemanticClass::kSidewalk);
      CHECK(s.front().first == Approx(0.12).margin(1e-6));
    }
    // No movable object within 1 m of a centre line.
    for (const sim::SceneObject& o : site.scene.objects) {
      INFO(o.id);
      CHECK(distance_to_object(site.scene, o, a, b) > 1.0f);
    }
  }
  // Vehicles are parked on the road, the rest stands off it.
  int vehicles = 0;
  for (const sim::SceneObject& o : site.scene.objects) {
    const bool vehicle = o.id.rfind("car_", 0) == 0 || o.id.rfind("van_", 0) == 0;
    vehicles += vehicle ? 1 : 0;
    CHECK(sim::is_drivable(net, o.position_m) == vehicle);
  }
  CHECK(vehicles == sim::SceneGeneratorConfig{}.num_vehicles);
}

TEST_CASE("the arcade is roof from above and open at 1 m height") {
  const sim::GeneratedSite& site = default_site();
  const sim::FlatScene& flat = default_flat();
  REQUIRE(site.arcades.size() == 1);
  const sim::Arcade& arcade = site.arcades[0];
  CHECK(arcade.clear_height_m == Approx(3.5f));
  // From above: the first surface is the building's roof.
  const Vector2f c = arcade.area_m.center();
  const auto s = default_caster().surfaces(c.x(), c.y());
  REQUIRE(s.size() >= 3);  // roof, arcade ceiling, paving
  CHECK(flat.triangle_class[s.back().second] == SemanticClass::kBuilding);
  CHECK(s.back().first == Approx(arcade.roof_z_m).margin(1e-4));
  CHECK(flat.triangle_class[s.front().second] == SemanticClass::kSidewalk);
  // At 1 m height a ray runs the passage's whole length without meeting anything.
  const Vector3d a(arcade.passage_a_m.x(), arcade.passage_a_m.y(), 1.0);
  const Vector3d b(arcade.passage_b_m.x(), arcade.passage_b_m.y(), 1.0);
  const Vector3d along = (b - a).normalized();
  CHECK(nearest_hit(flat, a + 0.05 * along, along, (b - a).norm() - 0.1).t < 0.0);
  // Across it, 1 m from one end: the back wall 1.5 m away on one side, open on the other.
  const Vector3d p = a + 1.0 * along, across(along.y(), -along.x(), 0.0);
  const Hit h1 = nearest_hit(flat, p, across, 50.0), h2 = nearest_hit(flat, p, -across, 50.0);
  const bool first_is_wall = h1.t >= 0.0 && (h2.t < 0.0 || h1.t < h2.t);
  const Hit wall = first_is_wall ? h1 : h2, open = first_is_wall ? h2 : h1;
  REQUIRE(wall.t >= 0.0);
  CHECK(wall.t == Approx(1.5).margin(1e-3));
  CHECK(flat.triangle_class[wall.triangle] == SemanticClass::kBuilding);
  CHECK((open.t < 0.0 || open.t > 1.6));
}

TEST_CASE("other sizes and settings generate consistent sites") {
  sim::SceneGeneratorConfig c;
  c.seed = 7;
  c.size_m = 90.0f;
  c.num_arcades = 3;
  c.num_vehicles = 5;
  c.num_containers = 0;
  c.ground_cell_m = 2.0f;
  const sim::GeneratedSite site = sim::generate_scene(c);
  const sim::FlatScene flat = sim::flatten(site.scene);
  const VerticalCaster caster(flat, c.size_m);
  for (double y = 0.4; y < 90.0; y += 3.1) {
    for (double x = 0.3; x < 90.0; x += 3.1) CHECK_FALSE(caster.surfaces(x, y).empty());
  }
  CHECK(site.scene.objects.size() <= 5);
  CHECK(site.arcades.size() <= 3);
  for (const Vector2f& p : site.streets.nodes_m)
    CHECK(flat.triangle_class[caster.surfaces(p.x(), p.y()).front().second] ==
          SemanticClass::kRoad);

  // What was asked for was placed: the five vehicles, on the road, and no container.
  int vehicles = 0, containers = 0;
  for (const sim::SceneObject& o : site.scene.objects) {
    const bool vehicle = o.id.rfind("car_", 0) == 0 || o.id.rfind("van_", 0) == 0;
    vehicles += vehicle ? 1 : 0;
    containers += o.id.rfind("container_", 0) == 0 ? 1 : 0;
    CHECK(sim::is_drivable(site.streets, o.position_m) == vehicle);
  }
  CHECK(vehicles == 5);
  CHECK(containers == 0);
  CHECK(site.scene.objects.size() == 5u);
  std::size_t obstacle_triangles = 0, vehicle_triangles = 0;
  for (const SemanticClass cls : flat.triangle_class) {
    obstacle_triangles += cls == SemanticClass::kObstacle ? 1 : 0;
    vehicle_triangles += cls == SemanticClass::kVehicle ? 1 : 0;
  }
  CHECK(obstacle_triangles == 0u);
  CHECK(vehicle_triangles > 0u);
  // Three arcades fit on this site, and each is in the geometry: roof above, the paving below,
  // the arcade's ceiling at its clear height between, and a passage open at 1 m height.
  CHECK(site.arcades.size() == 3u);
  for (const sim::Arcade& arcade : site.arcades) {
    CAPTURE(arcade.area_m.center().transpose());
    const Vector2f centre = arcade.area_m.center();
    const auto column = caster.surfaces(centre.x(), centre.y());
    REQUIRE(column.size() >= 3);
    CHECK(flat.triangle_class[column.back().second] == SemanticClass::kBuilding);
    CHECK(column.back().first == Approx(arcade.roof_z_m).margin(1e-4));
    CHECK(flat.triangle_class[column.front().second] == SemanticClass::kSidewalk);
    CHECK(column.front().first == Approx(arcade.floor_z_m).margin(1e-4));
    CHECK(std::any_of(column.begin(), column.end(), [&](const std::pair<double, std::uint32_t>& z) {
      return std::abs(z.first - (arcade.floor_z_m + arcade.clear_height_m)) < 1e-3;
    }));
    const Vector3d a(arcade.passage_a_m.x(), arcade.passage_a_m.y(), arcade.floor_z_m + 1.0);
    const Vector3d b(arcade.passage_b_m.x(), arcade.passage_b_m.y(), arcade.floor_z_m + 1.0);
    REQUIRE((b - a).norm() >= 10.0);
    const Vector3d along = (b - a).normalized();
    CHECK(nearest_hit(flat, a + 0.05 * along, along, (b - a).norm() - 0.1).t < 0.0);
  }
}

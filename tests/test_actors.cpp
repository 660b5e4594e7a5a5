// Tests of the moving actors: their layout on the streets, the LiDAR seeing each at its position
// at each firing's own time (motion blur over a revolution), and the camera at the image's time.
#include <tbb/global_control.h>

#include <Eigen/Geometry>
#include <algorithm>
#include <catch2/catch.hpp>
#include <cmath>
#include <cstring>
#include <vector>

#include "flat_scene.hpp"
#include "sim/actors.hpp"
#include "sim/hdl32e.hpp"
#include "sim/raycaster.hpp"
#include "sim/renderer.hpp"
#include "sim/scene.hpp"
#include "sim/scene_generator.hpp"

namespace {

using Eigen::Vector2d;
using Eigen::Vector3f;
using sim::ActorConfig;
using sim::Actors;
using sim::FlatScene;
using sim::SemanticClass;

// Flat ground z = 0 over [-200, 200]^2.
FlatScene ground() {
  FlatScene s;
  add_quad(s, {-200, -200, 0}, {200, -200, 0}, {200, 200, 0}, {-200, 200, 0}, SemanticClass::kRoad);
  s.bounds_m = Eigen::AlignedBox2f(Eigen::Vector2f(-200, -200), Eigen::Vector2f(200, 200));
  return s;
}

// One straight street along y at x = 0 from y = -150 to 150 (dead ends at both ends).
sim::StreetNetwork straight_street() {
  sim::StreetNetwork streets;
  streets.nodes_m = {{0.0f, -150.0f}, {0.0f, 150.0f}};
  streets.edges = {{0, 1}};
  streets.road_width_m = 8.0f;
  return streets;
}

// A square block with a spur: a loop and a dead end.
sim::StreetNetwork block_with_spur() {
  sim::StreetNetwork streets;
  streets.nodes_m = {{0.0f, 0.0f}, {60.0f, 0.0f}, {60.0f, 60.0f}, {0.0f, 60.0f}, {100.0f, 0.0f}};
  streets.edges = {{0, 1}, {1, 2}, {2, 3}, {3, 0}, {1, 4}};
  streets.road_width_m = 8.0f;
  return streets;
}

}  // namespace

TEST_CASE(
    "actors move continuously along their lane, sidewalk or kerb, through corners and dead ends") {
  ActorConfig config;
  config.vehicles = 4;
  config.cyclists = 3;
  config.pedestrians = 5;
  const sim::StreetNetwork streets = block_with_spur();
  const Actors actors(config, streets, 3.0f, 300.0, 11, 7, {});
  REQUIRE(actors.size() == 12);
  for (std::size_t a = 0; a < actors.size(); ++a) {
    CHECK(actors.instance(a) == 7 + a);
    CHECK(actors.actor_of_instance(actors.instance(a)) == static_cast<int>(a));
    const double dt = 0.05;
    for (double t = 0.0; t < 300.0; t += dt) {
      const sim::Pose2 p = actors.pose(a, t), q = actors.pose(a, t + dt);
      // No jump: at most the distance travelled (corners shorten it).
      REQUIRE((q.position_m - p.position_m).norm() <= actors.speed_mps(a) * dt * 1.001 + 1e-6);
      const float d = sim::distance_to_centre_line(streets, p.position_m.cast<float>());
      if (actors.kind(a) == sim::ActorKind::kPedestrian) {
        // On the sidewalk, except where crossing a street at a corner or a dead end.
        // (round a block's corner the nearest centre line is farther: up to the corner's diagonal).
        if (!sim::is_drivable(streets, p.position_m.cast<float>(), -1.0f))
          REQUIRE(d <= (4.0f + 3.0f) * 1.415f);
      } else {
        REQUIRE(d <= 4.0f);  // on the road
      }
    }
    CHECK(actors.speed_mps(a) > 0.0);
  }
  CHECK(actors.actor_of_instance(6) == -1);
  CHECK(actors.actor_of_instance(19) == -1);
  // Deterministic in the seed, different for another.
  const Actors again(config, streets, 3.0f, 300.0, 11, 7, {});
  const Actors other(config, streets, 3.0f, 300.0, 12, 7, {});
  CHECK(again.pose(3, 42.0).position_m == actors.pose(3, 42.0).position_m);
  CHECK(other.pose(3, 42.0).position_m != actors.pose(3, 42.0).position_m);
  CHECK_THROWS_AS(Actors(config, sim::StreetNetwork{}, 3.0f, 10.0, 1, 1, {}),
                  std::invalid_argument);
}

TEST_CASE("a moving triangle is hit where it is at the ray's time") {
  // A wall x = 10 + 2 t01 (it moves 2 m over the window), |y|, |z| <= 5.
  sim::MovingTriangles m;
  m.time_steps = 2;
  m.num_vertices = 4;
  for (const float x : {10.0f, 12.0f}) {
    m.vertices.insert(m.vertices.end(), {Vector3f(x, -5, -5), Vector3f(x, 5, -5), Vector3f(x, 5, 5),
                                         Vector3f(x, -5, 5)});
  }
  m.triangles = {{0, 1, 2}, {0, 2, 3}};
  m.semantic_class = {static_cast<std::uint16_t>(SemanticClass::kVehicle),
                      static_cast<std::uint16_t>(SemanticClass::kVehicle)};
  m.instance = {9, 9};
  sim::MovingRaycaster tracer;
  CHECK(tracer.empty());
  tracer.commit(m);
  for (const float t : {0.0f, 0.25f, 0.5f, 1.0f}) {
    const sim::MovingHit hit = tracer.intersect(Vector3f::Zero(), Vector3f::UnitX(), 100.0f, t);
    REQUIRE(hit.range_m >= 0.0f);
    CHECK(hit.range_m == Approx(10.0f + 2.0f * t).margin(1e-4));
    CHECK(std::abs(hit.surface.normal_x) == Approx(1.0f));
    CHECK(hit.surface.instance == 9);
  }
  CHECK(tracer.intersect(Vector3f::Zero(), Vector3f::UnitX(), 10.5f, 0.5f).range_m <
        0.0f);  // beyond tmax
  m.instance.pop_back();
  CHECK_THROWS_AS(tracer.commit(m), std::runtime_error);
}

TEST_CASE("a moving actor's points in one scan lie on it at their own firing times") {
  // A car driving towards a LiDAR that stands in its lane 15 m ahead, turned so that azimuth 0
  // (its +x) points at the car: the scan's first and last firings both meet the car's front,
  // which comes about 1 m nearer during the revolution.
  const FlatScene scene = ground();
  const sim::Raycaster raycaster(scene);
  ActorConfig config;
  config.vehicles = 1;
  config.vehicle_speed_mps = 10.0;
  const Actors actors(config, straight_street(), 3.0f, 60.0, 5, 1, {});
  REQUIRE(actors.size() == 1);
  const double revolution_s = sim::hdl32e_revolution_duration_s(10.0);
  double t0 = 20.0;  // a time mid-street, not in a U-turn
  while (std::abs(actors.pose(0, t0).position_m.y()) > 100.0 ||
         std::abs(actors.pose(0, t0 + 2.0).yaw_rad - actors.pose(0, t0).yaw_rad) > 1e-6) {
    t0 += 0.5;
    REQUIRE(t0 < 60.0);
  }
  const sim::Pose2 car = actors.pose(0, t0);
  const Eigen::Vector2d heading(std::cos(car.yaw_rad), std::sin(car.yaw_rad));
  const Eigen::Vector2d at = car.position_m + 15.0 * heading;
  Eigen::Isometry3f T_world_lidar = Eigen::Isometry3f::Identity();
  T_world_lidar.linear() =
      Eigen::AngleAxisf(static_cast<float>(car.yaw_rad + M_PI), Vector3f::UnitZ())
          .toRotationMatrix();
  T_world_lidar.translation() << static_cast<float>(at.x()), static_cast<float>(at.y()), 0.85f;
  sim::MovingRaycaster moving;
  moving.commit(actors.moving_triangles(t0, t0 + revolution_s, 5, at, 100.0));
  sim::Hdl32eConfig lidar;
  lidar.range_noise_sigma_m = 0.0f;
  const sim::LidarScan scan = sim::simulate_revolution(
      raycaster, [&](double) { return T_world_lidar; }, t0, lidar, 1, 0,
      sim::Hdl32eTracing::kPacket16, &moving);

  // Brute-force reference: the point's beam against the car's triangles placed at the car's exact
  // pose at the point's own time (Moller-Trumbore over every triangle).
  const sim::Mesh& mesh = actors.mesh(0);
  auto reference_range = [&](const Vector3f& origin, const Vector3f& dir, double t) {
    const Eigen::Isometry3f T = actors.T_world_actor(0, t);
    float best = -1.0f;
    for (const Eigen::Vector3i& tri : mesh.triangles) {
      const Vector3f a = T * mesh.vertices[tri[0]], b = T * mesh.vertices[tri[1]],
                     c = T * mesh.vertices[tri[2]];
      const Vector3f e1 = b - a, e2 = c - a, pv = dir.cross(e2);
      const float det = e1.dot(pv);
      if (std::abs(det) < 1e-9f) continue;
      const Vector3f tv = origin - a;
      const float u = tv.dot(pv) / det;
      const Vector3f qv = tv.cross(e1);
      const float v = dir.dot(qv) / det;
      const float r = e2.dot(qv) / det;
      if (u >= 0.0f && v >= 0.0f && u + v <= 1.0f && r > 0.0f && (best < 0.0f || r < best))
        best = r;
    }
    return best;
  };
  std::size_t on_car = 0, late = 0, late_off_frozen = 0;
  for (const sim::LidarPoint& p : scan.points) {
    if ((p.label >> 16) != actors.instance(0)) continue;
    CHECK((p.label & 0xFFFFu) == static_cast<std::uint32_t>(SemanticClass::kVehicle));
    ++on_car;
    const Vector3f dir = T_world_lidar.linear() * Vector3f(p.x, p.y, p.z).normalized();
    const float r = reference_range(T_world_lidar.translation(), dir, t0 + p.time_s);
    REQUIRE(r > 0.0f);
    REQUIRE(std::abs(r - p.range_m) <
            0.005f);  // 2 mm quantisation + the motion blur's interpolation
    // The car frozen where it was at the scan's start would be hit farther away by the beams of
    // the revolution's second half (it has come 0.4-0.6 m nearer by then).
    if (p.time_s > 0.05f) {
      ++late;
      const float frozen = reference_range(T_world_lidar.translation(), dir, t0);
      late_off_frozen += frozen < 0.0f || frozen - p.range_m > 0.3f ? 1 : 0;
    }
  }
  CHECK(on_car > 150);
  REQUIRE(late > 50);
  CHECK(late_off_frozen > late * 9 / 10);

  // One thread gives the same scan, with the beam model's sub-rays too.
  lidar.sub_rays = 8;
  const sim::LidarScan beam = sim::simulate_revolution(
      raycaster, [&](double) { return T_world_lidar; }, t0, lidar, 1, 0,
      sim::Hdl32eTracing::kPacket16, &moving);
  {
    const tbb::global_control one(tbb::global_control::max_allowed_parallelism, 1);
    const sim::LidarScan serial = sim::simulate_revolution(
        raycaster, [&](double) { return T_world_lidar; }, t0, lidar, 1, 0,
        sim::Hdl32eTracing::kPacket16, &moving);
    REQUIRE(serial.points.size() == beam.points.size());
    for (std::size_t i = 0; i < beam.points.size(); ++i)
      REQUIRE(std::memcmp(&serial.points[i], &beam.points[i], sizeof(sim::LidarPoint)) == 0);
  }
  lidar.sub_rays = 1;

  // The reference tracing (one ray at a time) gives the same scan bit for bit.
  const sim::LidarScan reference = sim::simulate_revolution(
      raycaster, [&](double) { return T_world_lidar; }, t0, lidar, 1, 0,
      sim::Hdl32eTracing::kSingleRay, &moving);
  REQUIRE(reference.points.size() == scan.points.size());
  for (std::size_t i = 0; i < scan.points.size(); ++i) {
    REQUIRE(reference.points[i].range_m == scan.points[i].range_m);
    REQUIRE(reference.points[i].label == scan.points[i].label);
  }
}

TEST_CASE("the camera sees the actors at the image's time, labelled by class") {
  const FlatScene scene = ground();
  ActorConfig config;
  config.pedestrians = 1;
  config.pedestrian_speed_mps = 1.0;
  const Actors actors(config, straight_street(), 3.0f, 60.0, 3, 1, {});
  sim::Renderer renderer(scene, sim::Appearance{});
  const sim::PinholeCamera camera = sim::PinholeCamera::from_hfov(160, 120, 90.0);
  // A camera 6 m behind the pedestrian at t = 10 s, looking along +x at it (OpenCV axes).
  const Eigen::Vector2d at = actors.pose(0, 10.0).position_m;
  Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
  T.linear() << 0, 0, 1, -1, 0, 0, 0, -1, 0;
  T.translation() << at.x() - 6.0, at.y(), 1.0;
  auto obstacle_pixels = [&](double t) {
    renderer.set_moving(actors.flat_at(t));
    const sim::CameraImage image = renderer.render_camera(T, camera);
    return cv::countNonZero(image.labels == static_cast<int>(SemanticClass::kObstacle));
  };
  CHECK(obstacle_pixels(10.0) > 40);
  CHECK(obstacle_pixels(40.0) == 0);  // 30 m further along the street: out of view
  renderer.set_moving(FlatScene{});
  CHECK(cv::countNonZero(renderer.render_camera(T, camera).labels ==
                         static_cast<int>(SemanticClass::kObstacle)) == 0);
}

// Faults injected into a mission (sim/faults.hpp, docs/SCENARIOS.md "Faults"): each fault on a
// small analytic trajectory gives exactly the poses and frames it should; the time-line rules
// are errors naming the fault; a simulated dataset with every fault reads back through the
// localizer's reader, and is the same whatever the thread count.
#include <tbb/global_control.h>
#include <unistd.h>
#include <yaml-cpp/yaml.h>

#include <catch2/catch.hpp>
#include <cmath>
#include <cstring>
#include <fstream>
#include <map>
#include <sstream>
#include <string>
#include <vector>

#include "command.hpp"
#include "flat_scene.hpp"
#include "localizer/dataset.hpp"
#include "localizer/velodyne_pcap.hpp"
#include "same_files.hpp"
#include "sim/faults.hpp"
#include "sim/raycaster.hpp"
#include "sim/simulate.hpp"
#include "sim/velodyne_pcap.hpp"
#include "temp_dir.hpp"
#include "ugvreg/constants.hpp"

namespace fs = std::filesystem;
using Eigen::Vector2d;

namespace {

using ugvreg::kPi;
double deg(double d) { return d * kPi / 180.0; }
double wrap(double a) { return std::atan2(std::sin(a), std::cos(a)); }

std::vector<double> every_second(double duration_s) {
  return sim::mission_frame_times(duration_s, 1.0, 100000);
}

sim::Fault kidnap(double t, std::vector<Vector2d> waypoints) {
  sim::Fault f;
  f.type = sim::FaultType::kKidnap;
  f.t_s = t;
  f.waypoints_m = std::move(waypoints);
  return f;
}
sim::Fault instant(sim::FaultType type, double t) {
  sim::Fault f;
  f.type = type;
  f.t_s = t;
  return f;
}
sim::Fault jump(double t, double step_m, double direction_deg, double yaw_deg) {
  sim::Fault f = instant(sim::FaultType::kSlamJump, t);
  f.step_m = step_m;
  f.direction_deg = direction_deg;
  f.yaw_deg = yaw_deg;
  return f;
}
sim::Fault lasting(sim::FaultType type, double t, double duration_s) {
  sim::Fault f = instant(type, t);
  f.duration_s = duration_s;
  return f;
}

sim::SlamDriftConfig no_drift() {
  sim::SlamDriftConfig c;
  c.scale_error = 0.0;
  c.heading_walk_rad_per_sqrt_m = 0.0;
  c.position_noise_m_per_sqrt_m = 0.0;
  return c;
}

sim::SlamDriftConfig drift() {
  sim::SlamDriftConfig c;
  c.scale_error = 0.02;
  c.heading_walk_rad_per_sqrt_m = 0.01;
  c.position_noise_m_per_sqrt_m = 0.02;
  return c;
}

void check_pose(const sim::Pose2& p, double x, double y, double yaw_deg) {
  CHECK(p.position_m.x() == Approx(x).margin(1e-9));
  CHECK(p.position_m.y() == Approx(y).margin(1e-9));
  CHECK(wrap(p.yaw_rad - deg(yaw_deg)) == Approx(0.0).margin(1e-9));
}

// a^-1 b, the pose of b in a's frame.
sim::Pose2 relative(const sim::Pose2& a, const sim::Pose2& b) {
  sim::Pose2 r;
  r.position_m = Eigen::Rotation2Dd(-a.yaw_rad) * (b.position_m - a.position_m);
  r.yaw_rad = wrap(b.yaw_rad - a.yaw_rad);
  return r;
}
sim::Pose2 compose(const sim::Pose2& a, const sim::Pose2& b) {
  sim::Pose2 r;
  r.position_m = a.position_m + Eigen::Rotation2Dd(a.yaw_rad) * b.position_m;
  r.yaw_rad = wrap(a.yaw_rad + b.yaw_rad);
  return r;
}

std::vector<std::vector<std::string>> csv_rows(const fs::path& file) {
  std::vector<std::vector<std::string>> rows;
  std::istringstream in(cli::read_text(file));
  std::string line;
  std::getline(in, line);  // header
  while (std::getline(in, line)) {
    std::vector<std::string> cells;
    std::size_t pos = 0;
    for (std::size_t comma; (comma = line.find(',', pos)) != std::string::npos; pos = comma + 1)
      cells.push_back(line.substr(pos, comma - pos));
    cells.push_back(line.substr(pos));
    rows.push_back(cells);
  }
  return rows;
}

// TUM lines as (t, x, y, z, qx, qy, qz, qw).
std::vector<std::vector<double>> tum(const fs::path& file) {
  std::vector<std::vector<double>> out;
  std::istringstream in(cli::read_text(file));
  std::string line;
  while (std::getline(in, line)) {
    if (line.empty() || line[0] == '#') continue;
    std::istringstream l(line);
    std::vector<double> v(8);
    for (double& x : v) l >> x;
    out.push_back(v);
  }
  return out;
}
double tum_yaw(const std::vector<double>& v) { return 2.0 * std::atan2(v[6], v[7]); }
double planar_distance(const std::vector<double>& a, const std::vector<double>& b) {
  return std::hypot(a[1] - b[1], a[2] - b[2]);
}

}  // namespace

// ---- kidnap ------------------------------------------------------------------------------------

TEST_CASE("kidnap: the true pose jumps to the new street, SLAM sees only the robot's own motion") {
  // East along y = 0 at 1 m/s; at t = 10 carried to (50, 50), facing north, on to (50, 100).
  const sim::Route route({{0, 0}, {100, 0}}, 1.0, 0.0);
  const std::vector<sim::Fault> faults{kidnap(10.0, {{50, 50}, {50, 100}})};
  const sim::MissionMotion motion(route, faults, 1.0, 0.0);
  REQUIRE(motion.legs().size() == 2);
  CHECK(motion.duration_s() == Approx(60.0));
  CHECK(motion.length_m() == Approx(60.0));
  check_pose(motion.at_time(9.0), 9, 0, 0);
  check_pose(motion.at_time(10.0), 50, 50, 90);  // at t_s the robot has been put down
  check_pose(motion.at_time(25.0), 50, 65, 90);
  check_pose(motion.leg_pose(0, 10.0), 10, 0, 0);  // where it was picked up

  const std::vector<double> times = every_second(motion.duration_s());
  REQUIRE(times.size() == 61);
  std::vector<sim::FaultRecord> records(1);
  const std::vector<sim::Pose2> slam =
      sim::simulate_slam(motion, times, faults, no_drift(), 1, &records);
  REQUIRE(slam.size() == 61);
  // SLAM never notices: a straight drive forward all along, 1 m per frame.
  for (std::size_t k = 0; k < slam.size(); ++k) {
    INFO("frame " << k);
    check_pose(slam[k], static_cast<double>(k), 0, 0);
  }
  // The route after the kidnap turns left: so does SLAM, in its own frame.
  const std::vector<sim::Fault> turning{kidnap(10.0, {{50, 50}, {50, 60}, {40, 60}})};
  const sim::MissionMotion m2(route, turning, 1.0, 0.0);
  const std::vector<sim::Pose2> s2 =
      sim::simulate_slam(m2, every_second(m2.duration_s()), turning, no_drift(), 1);
  REQUIRE(s2.size() == 31);
  check_pose(m2.at_time(25.0), 45, 60, 180);
  check_pose(s2[25], 20, 5, 90);
  check_pose(s2[30], 20, 10, 90);
}

TEST_CASE(
    "kidnap between two frames: the frame after it is on the new route, SLAM adds both parts") {
  // Picked up at the very end of the first route, half-way between frames 10 and 11.
  const sim::Route route({{0, 0}, {10.5, 0}}, 1.0, 0.0);
  const std::vector<sim::Fault> faults{kidnap(10.5, {{50, 50}, {50, 100}})};
  const sim::MissionMotion motion(route, faults, 1.0, 0.0);
  const std::vector<double> times = every_second(motion.duration_s());
  REQUIRE(times.size() == 61);
  check_pose(motion.at_time(times[10]), 10, 0, 0);
  check_pose(motion.at_time(times[11]), 50, 50.5, 90);
  const std::vector<sim::Pose2> slam = sim::simulate_slam(motion, times, faults, no_drift(), 1);
  check_pose(slam[10], 10, 0, 0);
  check_pose(slam[11], 11, 0, 0);  // 0.5 m before the pick-up, 0.5 m after
  check_pose(slam[60], 60, 0, 0);
  // The record: picked up at (10.5, 0) heading east, put down at (50, 50) heading north.
  std::size_t first = 0, last = 0;
  REQUIRE(sim::fault_frames(faults[0], times, &first, &last));
  CHECK(first == 11);
  CHECK(last == 11);
}

TEST_CASE(
    "two kidnaps chain three routes, and SLAM with drift is that of the motion without the jumps") {
  const sim::Route route({{0, 0}, {100, 0}}, 2.0, 0.0);
  const std::vector<sim::Fault> faults{kidnap(20.0, {{0, 50}, {0, 100}}),
                                       kidnap(10.0, {{50, 50}, {100, 50}})};
  const sim::MissionMotion motion(route, faults, 2.0, 0.0);
  REQUIRE(motion.legs().size() == 3);
  check_pose(motion.at_time(15.0), 60, 50, 0);
  check_pose(motion.at_time(21.0), 0, 52, 90);
  CHECK(motion.duration_s() == Approx(45.0));
  CHECK(motion.length_m() == Approx(20 + 20 + 50));
  // Drift: the increments are the same as those of one drive with the legs glued end to end:
  // the SLAM trajectory has no jump anywhere (each step is 2 m of the robot's own motion).
  const std::vector<double> times = every_second(motion.duration_s());
  const std::vector<sim::Pose2> slam = sim::simulate_slam(motion, times, faults, drift(), 5);
  for (std::size_t k = 1; k < slam.size(); ++k) {
    INFO("frame " << k);
    CHECK((slam[k].position_m - slam[k - 1].position_m).norm() == Approx(2.0 * 1.02).margin(0.15));
  }
}

// ---- slam_reset, slam_jump
// -----------------------------------------------------------------------

TEST_CASE("slam_reset: from t_s on SLAM is relative to the base pose at t_s") {
  const sim::Route route({{0, 0}, {30, 0}, {30, 30}}, 1.0, 0.0);
  const std::vector<double> times = every_second(route.duration_s());
  const sim::MissionMotion motion(route);
  const std::vector<sim::Fault> faults{instant(sim::FaultType::kSlamReset, 20.0)};
  std::vector<sim::FaultRecord> records(1);
  const std::vector<sim::Pose2> slam =
      sim::simulate_slam(motion, times, faults, no_drift(), 1, &records);
  REQUIRE(slam.size() == 61);
  check_pose(slam[19], 19, 0, 0);
  check_pose(slam[20], 0, 0, 0);  // the identity, exactly at the reset
  check_pose(slam[25], 5, 0, 0);
  check_pose(slam[40], 10, 10, 90);  // truth (30, 10) seen from (20, 0)
  check_pose(records[0].before, 20, 0, 0);
  check_pose(records[0].after, 0, 0, 0);
  // Between frames: frame 21 is 0.5 m past the reset.
  const std::vector<sim::Fault> between{instant(sim::FaultType::kSlamReset, 20.5)};
  const std::vector<sim::Pose2> s2 = sim::simulate_slam(motion, times, between, no_drift(), 1);
  check_pose(s2[20], 20, 0, 0);
  check_pose(s2[21], 0.5, 0, 0);
}

TEST_CASE(
    "slam_reset with drift: the drift model goes on, the poses after are the same relative "
    "motion") {
  const sim::Route route({{0, 0}, {40, 0}, {40, 40}}, 1.5, 4.0);
  const std::vector<double> times = every_second(route.duration_s());
  const sim::MissionMotion motion(route);
  const std::vector<sim::Pose2> plain = sim::simulate_slam(motion, times, {}, drift(), 9);
  CHECK(sim::simulate_slam(route, times, drift(), 9).back().position_m == plain.back().position_m);
  const std::size_t r = 30;
  const std::vector<sim::Pose2> reset = sim::simulate_slam(
      motion, times, {instant(sim::FaultType::kSlamReset, times[r])}, drift(), 9);
  for (std::size_t k = 0; k < r; ++k) {
    CHECK(reset[k].position_m == plain[k].position_m);  // bit for bit before the reset
    CHECK(reset[k].yaw_rad == plain[k].yaw_rad);
  }
  for (std::size_t k = r; k < times.size(); ++k) {
    INFO("frame " << k);
    const sim::Pose2 expected = relative(plain[r], plain[k]);
    CHECK((reset[k].position_m - expected.position_m).norm() == Approx(0.0).margin(1e-9));
    CHECK(wrap(reset[k].yaw_rad - expected.yaw_rad) == Approx(0.0).margin(1e-9));
  }
  // A different seed drifts differently after the reset too.
  const std::vector<sim::Pose2> other = sim::simulate_slam(
      motion, times, {instant(sim::FaultType::kSlamReset, times[r])}, drift(), 10);
  CHECK((other.back().position_m - reset.back().position_m).norm() > 1e-3);
}

TEST_CASE("slam_jump: every SLAM pose from t_s on carries the step, in the robot's frame at t_s") {
  const sim::Route route({{0, 0}, {100, 0}}, 1.0, 0.0);
  const std::vector<double> times = every_second(route.duration_s());
  const sim::MissionMotion motion(route);
  // 3 m to the left and 10 degrees counter-clockwise at t = 20.
  const std::vector<sim::Fault> faults{jump(20.0, 3.0, 90.0, 10.0)};
  std::vector<sim::FaultRecord> records(1);
  const std::vector<sim::Pose2> slam =
      sim::simulate_slam(motion, times, faults, no_drift(), 1, &records);
  check_pose(slam[19], 19, 0, 0);
  check_pose(slam[20], 20, 3, 10);
  check_pose(slam[30], 20 + 10 * std::cos(deg(10)), 3 + 10 * std::sin(deg(10)), 10);
  check_pose(records[0].before, 20, 0, 0);
  check_pose(records[0].after, 20, 3, 10);
  // A step straight ahead, no turn.
  const std::vector<sim::Pose2> ahead =
      sim::simulate_slam(motion, times, {jump(20.0, 2.0, 0.0, 0.0)}, no_drift(), 1);
  check_pose(ahead[20], 22, 0, 0);
  check_pose(ahead[50], 52, 0, 0);

  // With drift: the poses after are the un-jumped ones moved rigidly, J = T(t) step T(t)^-1.
  const std::vector<sim::Pose2> plain = sim::simulate_slam(motion, times, {}, drift(), 4);
  const std::vector<sim::Pose2> jumped =
      sim::simulate_slam(motion, times, {jump(times[20], 1.5, -30.0, -5.0)}, drift(), 4);
  sim::Pose2 step;
  step.position_m = 1.5 * Vector2d(std::cos(deg(-30)), std::sin(deg(-30)));
  step.yaw_rad = deg(-5);
  for (std::size_t k = 0; k < times.size(); ++k) {
    INFO("frame " << k);
    const sim::Pose2 expected =
        k < 20 ? plain[k] : compose(compose(plain[20], step), relative(plain[20], plain[k]));
    CHECK((jumped[k].position_m - expected.position_m).norm() == Approx(0.0).margin(1e-9));
    CHECK(wrap(jumped[k].yaw_rad - expected.yaw_rad) == Approx(0.0).margin(1e-9));
  }
}

// ---- blackouts: which frames
// ----------------------------------------------------------------------

TEST_CASE(
    "interval faults hit the frames from t_s up to t_s + duration_s (excluded), instant ones the "
    "first at or after t_s") {
  const std::vector<double> times = every_second(20.0);
  std::size_t first = 0, last = 0;
  REQUIRE(
      sim::fault_frames(lasting(sim::FaultType::kLidarBlackout, 5.0, 3.0), times, &first, &last));
  CHECK(first == 5);
  CHECK(last == 7);  // 8 is not hit: the interval is open at its end
  REQUIRE(
      sim::fault_frames(lasting(sim::FaultType::kCameraBlackout, 4.5, 1.0), times, &first, &last));
  CHECK(first == 5);
  CHECK(last == 5);
  CHECK_FALSE(
      sim::fault_frames(lasting(sim::FaultType::kCameraBlackout, 4.2, 0.5), times, &first, &last));
  REQUIRE(sim::fault_frames(instant(sim::FaultType::kSlamReset, 7.25), times, &first, &last));
  CHECK(first == 8);
  CHECK_FALSE(sim::fault_frames(instant(sim::FaultType::kSlamReset, 20.5), times, &first, &last));
  // Frames every 0.1 s accumulate rounding: the frame "at 6 s" is at 5.999999999999995 s, and a
  // fault at 6 s hits it (kFaultTimeTolerance_s), as it hits the frame "at 0.3 s".
  const std::vector<double> fine = sim::mission_frame_times(10.0, 0.1, 1000);
  REQUIRE(fine[60] < 6.0);
  REQUIRE(
      sim::fault_frames(lasting(sim::FaultType::kLidarBlackout, 6.0, 0.2), fine, &first, &last));
  CHECK(first == 60);
  CHECK(last == 61);
  REQUIRE(sim::fault_frames(instant(sim::FaultType::kSlamJump, 0.3), fine, &first, &last));
  CHECK(first == 3);
  CHECK(lasting(sim::FaultType::kLidarBlackout, 6.0, 0.2).hits(fine[60]));
  CHECK_FALSE(lasting(sim::FaultType::kLidarBlackout, 6.0, 0.2).hits(fine[62]));
  CHECK_FALSE(lasting(sim::FaultType::kLidarBlackout, 6.0, 0.2).hits(fine[59]));
}

// ---- lidar_occlusion ----------------------------------------------------------------------------

namespace {

// Flat ground (z = 0, road) around the origin and one small box face 1.5 m to the left of the
// LiDAR (x in [-0.3, 0.3], z in [0.5, 1.5] m, obstacle): nearer than the truck's side.
sim::FlatScene ground_and_box() {
  sim::FlatScene s;
  add_quad(s, {-60, -60, 0}, {60, -60, 0}, {60, 60, 0}, {-60, 60, 0}, sim::SemanticClass::kRoad);
  add_quad(s, {-0.3f, 1.5f, 0.5f}, {0.3f, 1.5f, 0.5f}, {0.3f, 1.5f, 1.5f}, {-0.3f, 1.5f, 1.5f},
           sim::SemanticClass::kObstacle);
  s.bounds_m = Eigen::AlignedBox2f(Eigen::Vector2f(-60, -60), Eigen::Vector2f(60, 60));
  return s;
}

std::uint32_t key_of(const sim::LidarPoint& p) {
  return (static_cast<std::uint32_t>(p.azimuth_centideg) << 8) | p.ring;
}

bool same_point(const sim::LidarPoint& a, const sim::LidarPoint& b) {
  return a.x == b.x && a.y == b.y && a.z == b.z && a.intensity == b.intensity && a.ring == b.ring &&
         a.time_s == b.time_s && a.azimuth_centideg == b.azimuth_centideg &&
         a.range_m == b.range_m && a.label == b.label;
}

}  // namespace

TEST_CASE(
    "lidar_occlusion: the sector's beams return from the truck's side, the rest is untouched") {
  const sim::Raycaster raycaster(ground_and_box());
  sim::Hdl32eConfig config;
  config.range_noise_sigma_m = 0.0f;
  const double h = 0.85;
  Eigen::Isometry3f T = Eigen::Isometry3f::Identity();
  T.translation() << 0.0f, 0.0f, static_cast<float>(h);
  const sim::LidarScan original = sim::simulate_revolution(
      raycaster, [&](double) { return T; }, 0.0, config, 7, 3);
  // The truck on the left: 3 m away, 40 degrees of azimuth, 2.5 m high.
  sim::Fault truck = lasting(sim::FaultType::kLidarOcclusion, 1.0, 5.0);
  truck.centre_deg = 90.0;
  truck.width_deg = 40.0;
  truck.distance_m = 3.0;
  truck.height_m = 2.5;
  sim::LidarScan scan = original;
  const std::size_t added = sim::occlude_scan(scan, truck, h, config, 7, 3);
  REQUIRE(added > 500);

  const std::uint32_t truck_label =
      static_cast<std::uint32_t>(sim::SemanticClass::kVehicle) | (0xFFFFu << 16);
  const int firings = sim::hdl32e_firings_per_revolution(config.rotation_hz);
  auto offset_of = [&](std::uint16_t azimuth) {
    return wrap(-(azimuth * (kPi / 18000.0)) - deg(90.0));
  };
  std::map<std::uint32_t, sim::LidarPoint> before, after;
  for (const sim::LidarPoint& p : original.points) before[key_of(p)] = p;
  std::size_t truck_points = 0;
  for (const sim::LidarPoint& p : scan.points) {
    after[key_of(p)] = p;
    if (p.label != truck_label) continue;
    ++truck_points;
    INFO("azimuth " << p.azimuth_centideg << " ring " << p.ring);
    // On the plane y = 3 (the left side), within the sector and the side's height.
    CHECK(std::abs(offset_of(p.azimuth_centideg)) <= deg(20.0) + 1e-9);
    CHECK(p.y == Approx(3.0).margin(0.002));
    CHECK(p.z >= -h - 0.002);
    CHECK(p.z <= 2.5 - h + 0.002);
    CHECK(p.intensity > 0.0f);
  }
  CHECK(truck_points == added);
  // Beam by beam: in the sector a beam that meets the side before its scene return (or without
  // one) returns from the truck; every other return is kept bit for bit; nothing else is added.
  const auto& elevations = sim::hdl32e_elevations_deg();
  std::size_t expected_truck = 0;
  for (int b = 0; b < firings; ++b) {
    const std::uint16_t azimuth = sim::hdl32e_azimuth_centideg(b, firings);
    const double offset = offset_of(azimuth);
    for (int l = 0; l < sim::kHdl32eNumLasers; ++l) {
      const std::uint16_t ring = sim::hdl32e_ring(l);
      const std::uint32_t key = (static_cast<std::uint32_t>(azimuth) << 8) | ring;
      const double el = deg(elevations[static_cast<std::size_t>(l)]);
      const double plane_range = 3.0 / (std::cos(el) * std::cos(offset));
      const double plane_z = 3.0 * std::tan(el) / std::cos(offset);
      const bool on_side = std::abs(offset) <= deg(20.0) && plane_z >= -h && plane_z <= 2.5 - h;
      const auto b_it = before.find(key), a_it = after.find(key);
      const bool scene_nearer = b_it != before.end() && b_it->second.range_m <= plane_range;
      if (on_side && !scene_nearer) {
        ++expected_truck;
        REQUIRE(a_it != after.end());
        CHECK(a_it->second.label == truck_label);
        CHECK(a_it->second.range_m == Approx(plane_range).margin(0.0011));
      } else if (b_it != before.end()) {
        REQUIRE(a_it != after.end());
        CHECK(same_point(a_it->second, b_it->second));
      } else {
        CHECK(a_it == after.end());
      }
    }
  }
  CHECK(expected_truck == added);
  // Nothing around (no ground either): the truck's side alone, from the ground up to 2.5 m.
  sim::LidarScan empty;
  const std::size_t alone = sim::occlude_scan(empty, truck, h, config, 7, 3);
  std::size_t expected_alone = 0;
  for (int b = 0; b < firings; ++b) {
    const double offset = offset_of(sim::hdl32e_azimuth_centideg(b, firings));
    for (int l = 0; l < sim::kHdl32eNumLasers; ++l) {
      const double plane_z =
          3.0 * std::tan(deg(elevations[static_cast<std::size_t>(l)])) / std::cos(offset);
      expected_alone += std::abs(offset) <= deg(20.0) && plane_z >= -h && plane_z <= 2.5 - h;
    }
  }
  CHECK(alone == expected_alone);
  CHECK(empty.points.size() == alone);
  for (const sim::LidarPoint& p : empty.points) {
    CHECK(p.z >= -h - 0.002);
    CHECK(p.z <= 2.5 - h + 0.002);
  }
  // The near box and the ground under the truck are still seen in the sector.
  std::size_t box = 0, ground_in_sector = 0;
  for (const sim::LidarPoint& p : scan.points) {
    if ((p.label & 0xFFFF) == static_cast<std::uint32_t>(sim::SemanticClass::kObstacle)) ++box;
    if ((p.label & 0xFFFF) == static_cast<std::uint32_t>(sim::SemanticClass::kRoad) &&
        std::abs(offset_of(p.azimuth_centideg)) <= deg(20.0))
      ++ground_in_sector;
  }
  CHECK(box > 20);
  CHECK(ground_in_sector > 100);
  // The occluded scan is still on the HDL-32E's firing grid: the packet writer takes it.
  const fs::path pcap = temp_path("test_faults_occluded_pcap");
  fs::create_directories(pcap);
  sim::VelodynePcapWriter writer(pcap / "x.pcap");
  CHECK_NOTHROW(writer.write(scan, config.rotation_hz));
  // Deterministic for a seed; with range noise, another seed gives other truck ranges.
  sim::LidarScan again = original;
  sim::occlude_scan(again, truck, h, config, 7, 3);
  REQUIRE(again.points.size() == scan.points.size());
  for (std::size_t i = 0; i < scan.points.size(); ++i)
    REQUIRE(same_point(again.points[i], scan.points[i]));
  config.range_noise_sigma_m = 0.05f;
  sim::LidarScan noisy_a = original, noisy_b = original;
  sim::occlude_scan(noisy_a, truck, h, config, 7, 3);
  sim::occlude_scan(noisy_b, truck, h, config, 8, 3);
  std::size_t differ = 0;
  for (std::size_t i = 0; i < std::min(noisy_a.points.size(), noisy_b.points.size()); ++i)
    differ += noisy_a.points[i].range_m != noisy_b.points[i].range_m;
  CHECK(differ > 100);
}

// ---- the time-line rules
// ---------------------------------------------------------------------------

TEST_CASE("faults outside the mission, overlapping or out of range are errors naming the fault") {
  // A 100 s route at 1 m/s, frames every second.
  auto why_of = [](std::vector<sim::Fault> faults) {
    std::string why;
    if (sim::check_faults(faults, 100.0, 1.0, 0.0, 1.0, 100000, &why)) return std::string();
    return why;
  };
  sim::Fault truck = lasting(sim::FaultType::kLidarOcclusion, 30.0, 5.0);
  sim::Fault wide = truck;
  wide.width_deg = 180.0;
  sim::Fault near = truck;
  near.distance_m = 0.1;
  sim::Fault trivial_jump = jump(10.0, 0.0, 45.0, 0.0);
  const std::vector<std::pair<std::vector<sim::Fault>, std::string>> cases{
      {{lasting(sim::FaultType::kLidarBlackout, 10.0, -2.0)}, "faults[0].duration_s must be > 0 s"},
      {{lasting(sim::FaultType::kCameraBlackout, 10.0, 0.0)}, "faults[0].duration_s must be > 0 s"},
      {{instant(sim::FaultType::kSlamReset, -1.0)}, "faults[0].t_s must be a time >= 0 s"},
      {{instant(sim::FaultType::kSlamReset, 0.0)},
       "faults[0].t_s: the slam_reset at 0 s must come after the mission's start"},
      {{instant(sim::FaultType::kSlamReset, 100.5)},
       "faults[0].t_s: the slam_reset at 100.5 s comes after the last frame (100 s"},
      {{lasting(sim::FaultType::kLidarBlackout, 98.0, 5.0)},
       "faults[0].t_s: the lidar_blackout at 98 s ends at 103 s, after the end of the mission (100 "
       "s)"},
      {{lasting(sim::FaultType::kLidarBlackout, 10.2, 0.5)}, "covers no frame (frames every 1 s)"},
      {{instant(sim::FaultType::kSlamReset, 5.0),
        lasting(sim::FaultType::kLidarBlackout, 10.0, 5.0), truck,
        lasting(sim::FaultType::kLidarBlackout, 33.0, 2.0)},
       "faults[2] (lidar_occlusion at 30 s) and faults[3] (lidar_blackout at 33 s) overlap in "
       "time"},
      {{lasting(sim::FaultType::kCameraBlackout, 10.0, 5.0),
        lasting(sim::FaultType::kCameraBlackout, 14.0, 5.0)},
       "one camera fault at a time"},
      {{instant(sim::FaultType::kSlamReset, 20.0), jump(20.0, 1.0, 0.0, 0.0)},
       "are two SLAM faults at the same time"},
      {{kidnap(0.0, {{1, 1}, {5, 1}})},
       "faults[0].t_s: the kidnap at 0 s must come after the start of the route being driven (the "
       "mission's start"},
      {{kidnap(101.0, {{1, 1}, {5, 1}})},
       "faults[0].t_s: the kidnap at 101 s comes after the end of the route being driven (100 s)"},
      {{kidnap(50.0, {{1, 1}, {11, 1}}), kidnap(70.0, {{1, 1}, {5, 1}})},
       "faults[1].t_s: the kidnap at 70 s comes after the end of the route being driven (60 s)"},
      {{kidnap(50.0, {{1, 1}, {1, 1}})},
       "faults[0].waypoints_m: a route needs at least two distinct waypoints"},
      {{kidnap(50.0, {{1, 1}})}, "faults[0].waypoints_m needs at least 2 waypoints"},
      {{kidnap(50.0, {{1, 1}, {NAN, 1}})}, "faults[0].waypoints_m[1] is not finite"},
      {{wide}, "faults[0].width_deg must be in (0, 170] degrees"},
      {{near}, "faults[0].distance_m must be in [0.5, 50] m"},
      {{trivial_jump}, "faults[0].step_m and yaw_deg are both 0"},
      {{jump(10.0, 2000.0, 0.0, 0.0)}, "faults[0].step_m must be in [0, 1000] m"},
      {std::vector<sim::Fault>(1001, instant(sim::FaultType::kSlamReset, 3.0)),
       "faults: 1001 faults, more than the limit of 1000"},
  };
  for (const auto& [faults, what] : cases) {
    INFO(what);
    CHECK_THAT(why_of(faults), Catch::Contains(what));
  }
  // What the rules allow: a camera blackout during a LiDAR one, back-to-back LiDAR faults, a
  // kidnap at a SLAM fault's time, a mission lengthened by a kidnap.
  CHECK(why_of({lasting(sim::FaultType::kCameraBlackout, 10.0, 5.0),
                lasting(sim::FaultType::kLidarBlackout, 12.0, 5.0),
                lasting(sim::FaultType::kLidarBlackout, 17.0, 2.0), truck}) == "");
  CHECK(why_of({kidnap(50.0, {{0, 0}, {0, 80}}), instant(sim::FaultType::kSlamReset, 50.0),
                lasting(sim::FaultType::kLidarBlackout, 120.0, 5.0)}) == "");
  // MissionMotion refuses the same kidnaps.
  CHECK_THROWS_WITH(sim::MissionMotion(sim::Route({{0, 0}, {100, 0}}, 1.0),
                                       {kidnap(101.0, {{1, 1}, {5, 1}})}, 1.0, 0.0),
                    Catch::Contains("faults[0].t_s: the kidnap at 101 s comes after the end"));
}

// ---- through a dataset on disk
// ---------------------------------------------------------------------

namespace {

// The courtyard (a 24 m site, its road along y = 3.5): 17 m east at 1.5 m/s, then a kidnap to
// the road's east end facing west; every fault once.
sim::SimulationConfig courtyard_with_faults() {
  sim::SimulationConfig c;
  c.name = "faults";
  c.scene_file = fs::path(UGVREG_SOURCE_DIR) / "scenes" / "courtyard" / "scene.yaml";
  c.waypoints_m = {{3.0, 3.5}, {20.0, 3.5}};
  c.frame_period_s = 1.0;
  c.aerial_resolution_m = 0.5;
  c.robot.camera = sim::PinholeCamera::from_hfov(32, 24, 90.0);
  c.seed = 4;
  c.faults = {lasting(sim::FaultType::kLidarBlackout, 2.0, 2.0),   // frames 2, 3
              lasting(sim::FaultType::kCameraBlackout, 4.0, 1.0),  // frame 4
              kidnap(6.0, {{20.0, 3.5}, {4.0, 3.5}}),  // frame 6 on: at (20, 3.5) facing west
              lasting(sim::FaultType::kLidarOcclusion, 8.0, 2.0),  // frames 8, 9
              instant(sim::FaultType::kSlamReset, 11.0),           // frame 11: identity
              jump(13.5, 2.0, 90.0, 10.0)};                        // frame 14 on
  c.faults[3].centre_deg = -90.0;
  c.faults[3].width_deg = 50.0;
  c.faults[3].distance_m = 2.5;
  return c;
}

}  // namespace

TEST_CASE("a dataset with every fault: frames.csv, scans, pcap, poses and truth/faults.yaml") {
  const fs::path dir = temp_path("test_faults_all");
  const sim::SimulationConfig config = courtyard_with_faults();
  std::string why;
  REQUIRE(config.IsValid(&why));
  const sim::SimulationSummary summary = sim::simulate(config, dir);
  // 6 s on the first route, then 16 m at 1.5 m/s: 16.67 s, frames 0 .. 16.
  REQUIRE(summary.num_frames == 17);
  CHECK(summary.route_length_m == Approx(9.0 + 16.0));

  const auto rows = csv_rows(dir / "sensor/frames.csv");
  REQUIRE(rows.size() == 17);
  for (std::size_t k = 0; k < rows.size(); ++k) {
    INFO("frame " << k);
    REQUIRE(rows[k].size() == 4);
    const bool lidar = k != 2 && k != 3, camera = k != 4;
    char name[32];
    std::snprintf(name, sizeof name, "%06zu", k);
    CHECK(rows[k][2] == (lidar ? "scans/" + std::string(name) + ".pcd" : ""));
    CHECK(rows[k][3] == (camera ? "images/" + std::string(name) + ".png" : ""));
    CHECK(fs::exists(dir / "sensor/scans" / (std::string(name) + ".pcd")) == lidar);
    CHECK(fs::exists(dir / "truth/labels" / (std::string(name) + ".label")) == lidar);
    CHECK(fs::exists(dir / "sensor/images" / (std::string(name) + ".png")) == camera);
    CHECK(fs::exists(dir / "truth/images" / (std::string(name) + "_label.png")) == camera);
  }

  // The localizer's reader accepts the empty cells: no scan (or no image) that frame.
  const localizer::Dataset d = localizer::Dataset::open(dir);
  REQUIRE(d.frames().size() == 17);
  CHECK(d.frames()[2].scan.empty());
  CHECK(d.frames()[3].scan.empty());
  CHECK_FALSE(d.frames()[4].scan.empty());
  CHECK(d.frames()[4].image.empty());
  CHECK(d.load_image(4).empty());
  CHECK(d.load_scan(5).points.size() > 1000);

  // The pcap holds the revolutions of the frames with a scan, and only those.
  const std::vector<localizer::VelodyneRevolution> revolutions =
      localizer::read_velodyne_pcap(dir / "sensor/lidar.pcap");
  REQUIRE(revolutions.size() == 15);
  std::vector<double> starts;
  for (const auto& r : revolutions)
    starts.push_back(r.t_start_s - static_cast<double>(sim::kVelodynePcapEpochUnix_s));
  for (std::size_t k = 0, r = 0; k < 17; ++k) {
    if (k == 2 || k == 3) continue;
    CHECK(starts[r++] == Approx(static_cast<double>(k)).margin(1e-3));
  }

  // The truck: its returns are instance 65535 in truth/labels (no scene object's), only in frames 8
  // and 9.
  auto truck_returns = [&](std::size_t k) {
    char name[32];
    std::snprintf(name, sizeof name, "%06zu", k);
    const std::string labels =
        cli::read_text(dir / "truth/labels" / (std::string(name) + ".label"));
    std::size_t n = 0;
    for (std::size_t i = 0; i + 4 <= labels.size(); i += 4) {
      std::uint32_t v = 0;
      std::memcpy(&v, labels.data() + i, 4);
      n += (v >> 16) == 0xFFFFu;
    }
    return n;
  };
  const std::size_t truck8 = truck_returns(8), truck9 = truck_returns(9);
  CHECK(truck8 > 500);
  CHECK(truck9 > 500);
  CHECK(truck_returns(7) == 0);
  CHECK(truck_returns(10) == 0);

  // Truth jumps at the kidnap, SLAM does not; SLAM is the identity at the reset and steps at the
  // jump.
  const auto truth = tum(dir / "truth/poses.txt"), slam = tum(dir / "sensor/slam.txt");
  REQUIRE(truth.size() == 17);
  REQUIRE(slam.size() == 17);
  CHECK(truth[5][1] == Approx(3.0 + 7.5).margin(1e-3));
  CHECK(truth[6][1] == Approx(20.0).margin(1e-3));
  CHECK(truth[6][2] == Approx(3.5).margin(1e-3));
  CHECK(std::abs(wrap(tum_yaw(truth[6]) - kPi)) < 1e-3);
  CHECK(truth[7][1] == Approx(18.5).margin(1e-3));
  CHECK(planar_distance(truth[5], truth[6]) > 9.0);
  CHECK(planar_distance(slam[5], slam[6]) == Approx(1.5).margin(0.05));
  for (std::size_t i = 1; i < 8; ++i)
    CHECK(slam[11][i] == (i == 7 ? 1.0 : 0.0));  // "0.0000 ... 1.0000000"
  CHECK(planar_distance(slam[10], slam[11]) > 5.0);
  CHECK(planar_distance(slam[11], slam[12]) == Approx(1.5).margin(0.05));
  // 0.75 m ahead, the step 2 m to the left and 10 degrees, 0.75 m ahead in the new heading.
  CHECK(planar_distance(slam[13], slam[14]) ==
        Approx(std::hypot(0.75 + 0.75 * std::cos(deg(10)), 2.0 + 0.75 * std::sin(deg(10))))
            .margin(0.05));
  CHECK(std::abs(wrap(tum_yaw(slam[14]) - tum_yaw(slam[13]))) ==
        Approx(deg(10.0)).margin(deg(1.0)));

  // truth/faults.yaml: what happened, in the scenario's order.
  const YAML::Node yaml = YAML::LoadFile((dir / "truth/faults.yaml").string());
  CHECK(yaml["format"].as<std::string>() == "ugvreg-faults-1");
  const YAML::Node f = yaml["faults"];
  REQUIRE(f.size() == 6);
  CHECK(f[0]["type"].as<std::string>() == "lidar_blackout");
  CHECK(f[0]["first_frame"].as<int>() == 2);
  CHECK(f[0]["last_frame"].as<int>() == 3);
  CHECK(f[1]["type"].as<std::string>() == "camera_blackout");
  CHECK(f[1]["first_frame"].as<int>() == 4);
  CHECK(f[1]["last_frame"].as<int>() == 4);
  CHECK(f[2]["type"].as<std::string>() == "kidnap");
  CHECK(f[2]["first_frame"].as<int>() == 6);
  CHECK(f[2]["truth_before"]["position_m"][0].as<double>() == Approx(12.0));
  CHECK(f[2]["truth_before"]["heading_deg"].as<double>() == Approx(0.0).margin(1e-3));
  CHECK(f[2]["truth_after"]["position_m"][0].as<double>() == Approx(20.0));
  CHECK(std::abs(f[2]["truth_after"]["heading_deg"].as<double>()) == Approx(180.0));
  CHECK(f[2]["waypoints_m"].size() == 2);
  CHECK(f[3]["type"].as<std::string>() == "lidar_occlusion");
  CHECK(f[3]["first_frame"].as<int>() == 8);
  CHECK(f[3]["last_frame"].as<int>() == 9);
  CHECK(f[3]["truck_points"].as<std::size_t>() == truck8 + truck9);
  CHECK(f[3]["centre_deg"].as<double>() == -90.0);
  CHECK(f[4]["type"].as<std::string>() == "slam_reset");
  CHECK(f[4]["first_frame"].as<int>() == 11);
  CHECK(f[4]["slam_before"]["position_m"][0].as<double>() == Approx(slam[10][1]).margin(2.0));
  CHECK(f[5]["type"].as<std::string>() == "slam_jump");
  CHECK(f[5]["first_frame"].as<int>() == 14);
  const double jumped = std::hypot(f[5]["slam_after"]["position_m"][0].as<double>() -
                                       f[5]["slam_before"]["position_m"][0].as<double>(),
                                   f[5]["slam_after"]["position_m"][1].as<double>() -
                                       f[5]["slam_before"]["position_m"][1].as<double>());
  CHECK(jumped == Approx(2.0).margin(1e-3));

  // A dataset without faults says so.
  sim::SimulationConfig plain = config;
  plain.faults.clear();
  plain.waypoints_m = {{3.0, 3.5}, {6.0, 3.5}};
  const fs::path plain_dir = temp_path("test_faults_plain");
  sim::simulate(plain, plain_dir);
  CHECK(cli::read_text(plain_dir / "truth/faults.yaml") == "format: ugvreg-faults-1\nfaults: []\n");
}

TEST_CASE("the same faults and seed give a byte-identical dataset for 1 and 2 threads") {
  const fs::path a = temp_path("test_faults_threads1"), b = temp_path("test_faults_threads2");
  sim::SimulationConfig config = courtyard_with_faults();
  config.lidar.range_noise_sigma_m = 0.03f;  // the truck's returns draw noise too
  config.lidar.dropout_probability = 0.1f;
  {
    tbb::global_control one(tbb::global_control::max_allowed_parallelism, 1);
    sim::simulate(config, a);
  }
  {
    tbb::global_control two(tbb::global_control::max_allowed_parallelism, 2);
    sim::simulate(config, b);
  }
  const std::size_t files = check_same_files(a, b);
  std::size_t files_b = 0;
  for (const auto& e : fs::recursive_directory_iterator(b)) files_b += e.is_regular_file();
  CHECK(files == files_b);
  CHECK(files > 40);
}

TEST_CASE("simulate refuses a fault beyond the driven route before writing anything") {
  sim::SimulationConfig config = courtyard_with_faults();
  config.faults = {lasting(sim::FaultType::kLidarBlackout, 10.0, 5.0)};  // the route lasts 11.3 s
  std::string why;
  CHECK_FALSE(config.IsValid(&why));
  CHECK_THAT(
      why,
      Catch::Contains(
          "faults[0].t_s: the lidar_blackout at 10 s ends at 15 s, after the end of the mission"));
  const fs::path dir = temp_path("test_faults_refused");
  CHECK_THROWS_WITH(sim::simulate(config, dir), Catch::Contains("faults[0].t_s"));
  CHECK_FALSE(fs::exists(dir));
  // A kidnap waypoint outside the site is named like the route's.
  config.faults = {kidnap(5.0, {{20.0, 3.5}, {40.0, 3.5}})};
  CHECK_THROWS_WITH(
      sim::simulate(config, dir),
      Catch::Contains(
          "faults[0].waypoints_m[1] (40, 3.5) lies outside the site [0, 24] x [0, 24]"));
  CHECK_FALSE(fs::exists(dir));
}

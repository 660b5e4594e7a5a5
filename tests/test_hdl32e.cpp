// Tests of the HDL-32E simulator on analytic scenes: beam table, timing, ranges, conventions,
// motion distortion, determinism, intensity and labels.
#include <tbb/global_control.h>

#include <Eigen/Geometry>
#include <algorithm>
#include <catch2/catch.hpp>
#include <cmath>
#include <cstring>
#include <limits>
#include <set>
#include <vector>

#include "flat_scene.hpp"
#include "sim/hdl32e.hpp"
#include "sim/raycaster.hpp"
#include "sim/scene.hpp"
#include "sim/scene_generator.hpp"
#include "ugvreg/constants.hpp"

namespace {

using Eigen::Vector3f;
using sim::FlatScene;
using sim::Hdl32eConfig;
using sim::LidarPoint;
using sim::LidarScan;
using sim::SemanticClass;

using ugvreg::kPi;

// A wall x = x_m facing the origin, spanning y in [-half_y, half_y], z in [-half_z, half_z].
void add_wall_x(FlatScene& s, float x_m, float half_y, float half_z,
                SemanticClass cls = SemanticClass::kBuilding, std::uint16_t instance = 0) {
  add_quad(s, {x_m, -half_y, -half_z}, {x_m, half_y, -half_z}, {x_m, half_y, half_z},
           {x_m, -half_y, half_z}, cls, instance);
}

// The closed box room [lo, hi]; face k (0..5 = -x, +x, -y, +y, floor, ceiling) has class
// kClasses[k] and instance k + 1.
const SemanticClass kFaceClasses[6] = {SemanticClass::kBuilding, SemanticClass::kVehicle,
                                       SemanticClass::kObstacle, SemanticClass::kTreeTrunk,
                                       SemanticClass::kSidewalk, SemanticClass::kGrass};
FlatScene box_room(const Vector3f& lo, const Vector3f& hi) {
  FlatScene s;
  auto c = [&](int i) {
    return Vector3f(i & 1 ? hi.x() : lo.x(), i & 2 ? hi.y() : lo.y(), i & 4 ? hi.z() : lo.z());
  };
  add_quad(s, c(0), c(2), c(6), c(4), kFaceClasses[0], 1);
  add_quad(s, c(1), c(3), c(7), c(5), kFaceClasses[1], 2);
  add_quad(s, c(0), c(1), c(5), c(4), kFaceClasses[2], 3);
  add_quad(s, c(2), c(3), c(7), c(6), kFaceClasses[3], 4);
  add_quad(s, c(0), c(1), c(3), c(2), kFaceClasses[4], 5);
  add_quad(s, c(4), c(5), c(7), c(6), kFaceClasses[5], 6);
  return s;
}

// The unit direction of a point from its ring and packet azimuth (the documented convention).
Vector3f beam_direction(const LidarPoint& p) {
  const double el =
      sim::hdl32e_elevations_deg()[static_cast<std::size_t>(sim::hdl32e_laser(p.ring))] * kPi /
      180.0;
  const double az = p.azimuth_centideg * kPi / 18000.0;
  return Vector3f(static_cast<float>(std::cos(el) * std::cos(az)),
                  static_cast<float>(-std::cos(el) * std::sin(az)),
                  static_cast<float>(std::sin(el)));
}

std::function<Eigen::Isometry3f(double)> static_pose(
    const Eigen::Isometry3f& T = Eigen::Isometry3f::Identity()) {
  return [T](double) { return T; };
}

Hdl32eConfig all_returns_config() {
  Hdl32eConfig c;
  c.min_intensity = 0.0f;  // keep grazing returns: the geometry is under test
  return c;
}

bool same_point(const LidarPoint& a, const LidarPoint& b) {
  return std::memcmp(&a.x, &b.x, sizeof(float)) == 0 &&
         std::memcmp(&a.y, &b.y, sizeof(float)) == 0 &&
         std::memcmp(&a.z, &b.z, sizeof(float)) == 0 && a.intensity == b.intensity &&
         a.ring == b.ring && a.time_s == b.time_s && a.azimuth_centideg == b.azimuth_centideg &&
         a.range_m == b.range_m && a.label == b.label;
}

bool same_scan(const LidarScan& a, const LidarScan& b) {
  if (a.t_start_s != b.t_start_s || a.points.size() != b.points.size()) return false;
  for (std::size_t i = 0; i < a.points.size(); ++i) {
    if (!same_point(a.points[i], b.points[i])) return false;
  }
  return true;
}

}  // namespace

TEST_CASE("the beam table is the real HDL-32E's, in firing order, and rings rank elevations") {
  const float expected[32] = {-30.67f, -9.33f, -29.33f, -8.00f, -28.00f, -6.67f, -26.67f, -5.33f,
                              -25.33f, -4.00f, -24.00f, -2.67f, -22.67f, -1.33f, -21.33f, 0.00f,
                              -20.00f, 1.33f,  -18.67f, 2.67f,  -17.33f, 4.00f,  -16.00f, 5.33f,
                              -14.67f, 6.67f,  -13.33f, 8.00f,  -12.00f, 9.33f,  -10.67f, 10.67f};
  const auto& table = sim::hdl32e_elevations_deg();
  for (int l = 0; l < 32; ++l) CHECK(table[static_cast<std::size_t>(l)] == expected[l]);
  // Rings: 0 = lowest; consecutive rings are 4/3 deg apart; laser <-> ring is a bijection.
  CHECK(sim::hdl32e_ring(0) == 0);
  CHECK(sim::hdl32e_ring(31) == 31);
  CHECK(sim::hdl32e_ring(1) == 16);   // -9.33
  CHECK(sim::hdl32e_ring(15) == 23);  // 0.00
  for (std::uint16_t r = 0; r < 32; ++r) {
    CHECK(sim::hdl32e_ring(sim::hdl32e_laser(r)) == r);
    if (r > 0) {
      const float step =
          table[static_cast<std::size_t>(sim::hdl32e_laser(r))] -
          table[static_cast<std::size_t>(sim::hdl32e_laser(static_cast<std::uint16_t>(r - 1)))];
      CHECK(step == Approx(4.0f / 3.0f).margin(0.011));
    }
  }
  CHECK_THROWS(sim::hdl32e_laser(32));
}

TEST_CASE("firings, rays and laser times per revolution follow the timing formula") {
  CHECK(sim::hdl32e_firings_per_revolution(5.0) == 4340);
  CHECK(sim::hdl32e_firings_per_revolution(10.0) == 2170);
  CHECK(sim::hdl32e_firings_per_revolution(20.0) == 1085);
  CHECK(32 * sim::hdl32e_firings_per_revolution(10.0) == 69440);
  CHECK(sim::hdl32e_revolution_duration_s(10.0) == Approx(2170 * 46.080e-6));
  CHECK(sim::hdl32e_laser_time_s(0, 0) == 0.0);
  CHECK(sim::hdl32e_laser_time_s(0, 1) == 0.0);
  CHECK(sim::hdl32e_laser_time_s(0, 2) == Approx(1.152e-6));
  CHECK(sim::hdl32e_laser_time_s(3, 31) == Approx(3 * 46.080e-6 + 15 * 1.152e-6));
  CHECK(sim::hdl32e_azimuth_centideg(0, 2170) == 0);
  CHECK(sim::hdl32e_azimuth_centideg(1085, 2170) == 18000);
  CHECK(sim::hdl32e_azimuth_centideg(2169, 2170) == 35983);

  // A closed room returns every ray: the points are then exactly the rays, in firing order.
  const sim::Raycaster rc(box_room({-5, -4, -1.5f}, {5, 4, 2.5f}));
  for (const double hz : {5.0, 10.0, 20.0}) {
    Hdl32eConfig config = all_returns_config();
    config.rotation_hz = hz;
    const int firings = sim::hdl32e_firings_per_revolution(hz);
    const LidarScan scan = sim::simulate_revolution(rc, static_pose(), 2.5, config, 1, 0);
    REQUIRE(scan.points.size() == static_cast<std::size_t>(32 * firings));
    CHECK(scan.t_start_s == 2.5);
    for (std::size_t k = 0; k < scan.points.size(); ++k) {
      const int b = static_cast<int>(k / 32), l = static_cast<int>(k % 32);
      const LidarPoint& p = scan.points[k];
      REQUIRE(p.time_s == static_cast<float>(sim::hdl32e_laser_time_s(b, l)));
      REQUIRE(p.ring == sim::hdl32e_ring(l));
      REQUIRE(p.azimuth_centideg == sim::hdl32e_azimuth_centideg(b, firings));
      if (k > 0) REQUIRE(p.time_s >= scan.points[k - 1].time_s);  // monotone in firing-major order
    }
    CHECK(scan.points.back().time_s < 1.0 / hz);
    CHECK(scan.points.back().time_s > 0.99 / hz);
  }
}

TEST_CASE("closed box room: every range is the analytic distance, labels name the face") {
  const Vector3f lo(-5, -4, -1.5f), hi(5, 4, 2.5f);
  const Vector3f sensor(0.3f, -0.2f, 0.1f);
  const sim::Raycaster rc(box_room(lo, hi));
  const Hdl32eConfig config = all_returns_config();
  Eigen::Isometry3f T = Eigen::Isometry3f::Identity();
  T.translation() = sensor;
  const LidarScan scan = sim::simulate_revolution(rc, static_pose(T), 0.0, config, 42, 3);
  REQUIRE(scan.points.size() == 69440u);

  // 4 sigma + 1 mm for (nearly) all: a Gaussian exceeds 4.1 sigma with probability 4e-5, i.e.
  // about 3 times in 69,440 rays, so a few may reach 5 sigma (none beyond, for this seed).
  const float sigma = config.range_noise_sigma_m;
  const float tolerance = 4.0f * sigma + 0.001f;
  int beyond_4_sigma = 0;
  int worst_face_mismatch = 0;
  double residual_sum = 0.0, residual_sq = 0.0;
  for (const LidarPoint& p : scan.points) {
    const Vector3f d = beam_direction(p);
    // The nearest of the six planes along d: face 2k (low) or 2k+1 (high) of axis k.
    float expected = std::numeric_limits<float>::infinity();
    int face = -1;
    for (int k = 0; k < 3; ++k) {
      if (d[k] == 0.0f) continue;
      const float t = ((d[k] > 0 ? hi[k] : lo[k]) - sensor[k]) / d[k];
      if (t < expected) {
        expected = t;
        face = 2 * k + (d[k] > 0 ? 1 : 0);
      }
    }
    REQUIRE(std::abs(p.range_m - expected) <= 5.0f * sigma + 0.001f);
    if (std::abs(p.range_m - expected) > tolerance) ++beyond_4_sigma;
    residual_sum += static_cast<double>(p.range_m - expected);
    residual_sq += static_cast<double>((p.range_m - expected) * (p.range_m - expected));
    // The point lies along its ring/azimuth beam at its range (the documented convention).
    REQUIRE((Vector3f(p.x, p.y, p.z) - p.range_m * d).norm() < 1e-4f);
    // Range quantised to 2 mm.
    REQUIRE(std::abs(p.range_m / 0.002f - std::round(p.range_m / 0.002f)) < 1e-3f);
    // Away from edges (where either face may be nearest within float error), the label is the
    // face's.
    const std::uint32_t expected_label = static_cast<std::uint32_t>(kFaceClasses[face]) |
                                         (static_cast<std::uint32_t>(face + 1) << 16);
    if (p.label != expected_label) ++worst_face_mismatch;
  }
  CHECK(beyond_4_sigma <= 7);        // 0.01 %
  CHECK(worst_face_mismatch <= 40);  // only rays within float error of an edge
  const double n = static_cast<double>(scan.points.size());
  const double mean = residual_sum / n;
  const double sd = std::sqrt(residual_sq / n - mean * mean);
  CHECK(std::abs(mean) < 2e-4);             // Gaussian noise is unbiased ...
  CHECK(sd == Approx(0.01).epsilon(0.03));  // ... with sigma 1 cm (plus 2 mm quantisation)
}

TEST_CASE("range noise is Gaussian with the configured sigma: mean, spread, quantiles and tails") {
  // sigma = 5 cm, so the 2 mm quantisation adds only 0.01 % to the variance. Three revolutions
  // in the box room give n = 208,320 standardised residuals z = (range - analytic) / sigma.
  const Vector3f lo(-6, -5, -2.0f), hi(6, 5, 3.0f);
  const sim::Raycaster rc(box_room(lo, hi));
  Hdl32eConfig config = all_returns_config();
  config.range_noise_sigma_m = 0.05f;
  std::vector<double> z;
  for (std::uint64_t rev = 0; rev < 3; ++rev) {
    const LidarScan scan = sim::simulate_revolution(rc, static_pose(), 0.0, config, 99, rev);
    REQUIRE(scan.points.size() == 69440u);
    for (const LidarPoint& p : scan.points) {
      const Vector3f d = beam_direction(p);
      float expected = std::numeric_limits<float>::infinity();
      for (int k = 0; k < 3; ++k) {
        if (d[k] != 0.0f) expected = std::min(expected, (d[k] > 0 ? hi[k] : lo[k]) / d[k]);
      }
      z.push_back(static_cast<double>(p.range_m - expected) / 0.05);
    }
  }
  const double n = static_cast<double>(z.size());
  double sum = 0.0, sq = 0.0, worst = 0.0;
  for (double v : z) {
    sum += v;
    sq += v * v;
    worst = std::max(worst, std::abs(v));
  }
  const double mean = sum / n;
  CHECK(std::abs(mean) < 5.0 / std::sqrt(n));                           // 5 standard errors: 0.011
  CHECK(std::sqrt(sq / n - mean * mean) == Approx(1.0).epsilon(0.01));  // 6 standard errors
  CHECK(worst < 6.5);  // P(|z| > 6.5) = 8e-11 per draw
  // Two-sided fractions against the normal distribution, each within 5 binomial standard errors;
  // |z| > 2 and beyond come from the tail branch of the quantile function (|u - 0.5| > 0.47575).
  auto fraction = [&z](auto pred) {
    return static_cast<double>(std::count_if(z.begin(), z.end(), pred)) /
           static_cast<double>(z.size());
  };
  auto near = [n](double measured, double p) {
    return std::abs(measured - p) <= 5.0 * std::sqrt(p * (1.0 - p) / n);
  };
  CHECK(near(fraction([](double v) { return std::abs(v) < 0.5; }), 0.382925));
  CHECK(near(fraction([](double v) { return std::abs(v) > 1.0; }), 0.317311));
  CHECK(near(fraction([](double v) { return v > 2.0; }), 0.022750));
  CHECK(near(fraction([](double v) { return v < -2.0; }), 0.022750));
  CHECK(near(fraction([](double v) { return std::abs(v) > 3.0; }), 0.0026998));
  CHECK(near(fraction([](double v) { return std::abs(v) > 4.0; }), 6.334e-5));
}

TEST_CASE(
    "a single wall: exact ranges, points only within the wall's azimuth span, sky elsewhere") {
  FlatScene s;
  add_wall_x(s, 10.0f, 5.0f, 20.0f);
  const sim::Raycaster rc(s);
  Hdl32eConfig config = all_returns_config();
  config.range_noise_sigma_m = 0.0f;
  const LidarScan scan = sim::simulate_revolution(rc, static_pose(), 0.0, config, 7, 0);

  // The wall subtends |tan(a)| <= 0.5 for every laser (x = 10, |y| <= 5): count those firings.
  int firings_on_wall = 0;
  for (int b = 0; b < 2170; ++b) {
    const double a = sim::hdl32e_azimuth_centideg(b, 2170) * kPi / 18000.0;
    if (std::cos(a) > 0.0 && std::abs(std::tan(a)) <= 0.5) ++firings_on_wall;
  }
  CHECK(scan.points.size() == static_cast<std::size_t>(32 * firings_on_wall));
  for (const LidarPoint& p : scan.points) {
    const Vector3f d = beam_direction(p);
    const float expected = 10.0f / d.x();
    REQUIRE(p.range_m == Approx(0.002f * std::round(expected / 0.002f)).margin(2e-5));
    REQUIRE(p.x == Approx(10.0f).margin(0.002));
    REQUIRE(std::abs(p.y) <= 5.0f + 0.002f);
    REQUIRE((p.azimuth_centideg <= 2657 || p.azimuth_centideg >= 33343));
  }
  // Azimuth grows clockwise seen from above: a little past 0 looks right (y < 0).
  const auto right = std::find_if(scan.points.begin(), scan.points.end(), [](const LidarPoint& p) {
    return p.azimuth_centideg > 1000 && p.azimuth_centideg < 2000;
  });
  REQUIRE(right != scan.points.end());
  CHECK(right->y < 0.0f);
}

TEST_CASE("no returns toward open sky, and a ground-only scene returns only downward beams") {
  FlatScene s;
  add_quad(s, {-500, -500, 0}, {500, -500, 0}, {500, 500, 0}, {-500, 500, 0}, SemanticClass::kGrass,
           0);
  const sim::Raycaster rc(s);
  Eigen::Isometry3f T = Eigen::Isometry3f::Identity();
  T.translation() = Vector3f(3, 4, 1.8f);
  const LidarScan scan =
      sim::simulate_revolution(rc, static_pose(T), 0.0, all_returns_config(), 5, 0);
  std::set<std::uint16_t> rings;
  for (const LidarPoint& p : scan.points) {
    rings.insert(p.ring);
    REQUIRE(p.z == Approx(-1.8f).margin(0.05));
  }
  // The 23 downward lasers (-30.67 .. -1.33 deg) hit the ground within 100 m; 0 deg and up never.
  CHECK(rings.size() == 23u);
  CHECK(*rings.rbegin() == 22);
  CHECK(scan.points.size() == 23u * 2170u);

  const sim::Raycaster empty(FlatScene{});
  CHECK(sim::simulate_revolution(empty, static_pose(), 0.0, Hdl32eConfig{}, 5, 0).points.empty());
}

TEST_CASE("range limits and drop-out probability") {
  // Every beam hits the room at 1.5 .. 6.9 m. The noise of a ray depends only on its index, so a
  // range limit keeps exactly the points of the unlimited scan that lie within it.
  const sim::Raycaster rc(box_room({-5, -4, -1.5f}, {5, 4, 2.5f}));
  const LidarScan all =
      sim::simulate_revolution(rc, static_pose(), 0.0, all_returns_config(), 1, 0);
  REQUIRE(all.points.size() == 69440u);
  const auto count_all = [&all](auto keep) {
    return static_cast<std::size_t>(std::count_if(all.points.begin(), all.points.end(), keep));
  };
  Hdl32eConfig config = all_returns_config();
  config.max_range_m = 3.0f;
  const LidarScan near_only = sim::simulate_revolution(rc, static_pose(), 0.0, config, 1, 0);
  CHECK_FALSE(near_only.points.empty());
  for (const LidarPoint& p : near_only.points) REQUIRE(p.range_m <= 3.0f);
  CHECK(near_only.points.size() ==
        count_all([](const LidarPoint& p) { return p.range_m <= 3.0f; }));

  config = all_returns_config();
  config.min_range_m = 4.5f;
  const LidarScan far_only = sim::simulate_revolution(rc, static_pose(), 0.0, config, 1, 0);
  REQUIRE_FALSE(far_only.points.empty());
  float nearest = std::numeric_limits<float>::infinity();
  for (const LidarPoint& p : far_only.points) {
    REQUIRE(p.range_m >= 4.5f);
    nearest = std::min(nearest, p.range_m);
  }
  CHECK(nearest < 4.6f);  // the limit cuts the walls, it does not empty the scan
  const std::size_t beyond = count_all([](const LidarPoint& p) { return p.range_m >= 4.5f; });
  CHECK(beyond > 10000u);
  CHECK(far_only.points.size() == beyond);
  CHECK(std::count_if(far_only.points.begin(), far_only.points.end(),
                      [](const LidarPoint& p) { return p.range_m < 5.5f; }) > 1000);

  config = all_returns_config();
  config.dropout_probability = 0.3f;
  const std::size_t kept =
      sim::simulate_revolution(rc, static_pose(), 0.0, config, 1, 0).points.size();
  CHECK(static_cast<double>(kept) / 69440.0 == Approx(0.7).margin(0.01));
}

TEST_CASE("motion distortion: a moving sensor sees a wall move, a static one does not") {
  FlatScene s;
  add_wall_x(s, 20.0f, 60.0f, 30.0f);
  const sim::Raycaster rc(s);
  const Hdl32eConfig config;  // defaults
  const float speed_mps = 10.0f;
  const auto moving = [speed_mps](double t) {
    Eigen::Isometry3f T = Eigen::Isometry3f::Identity();
    T.translation().x() = speed_mps * static_cast<float>(t - 1.0);  // at x = 0 when t = 1
    return T;
  };
  const LidarScan scan = sim::simulate_revolution(rc, moving, 1.0, config, 9, 0);
  const LidarScan still = sim::simulate_revolution(rc, static_pose(), 1.0, config, 9, 0);
  REQUIRE(scan.points.size() > 10000u);
  const float tolerance = 4.0f * config.range_noise_sigma_m + 0.001f + speed_mps * 17.3e-6f;
  float first_x = 0.0f, last_x = 0.0f;
  for (const LidarPoint& p : scan.points) {
    REQUIRE(std::abs(p.x - (20.0f - speed_mps * p.time_s)) <=
            tolerance);  // each point at its own time
    if (p.ring == 23 && p.azimuth_centideg == 0) first_x = p.x;
    if (p.ring == 23) last_x = p.x;  // the last firing that sees the wall, azimuth just below 360
  }
  CHECK(first_x - last_x == Approx(speed_mps * 2169 * 46.08e-6).margin(tolerance));
  for (const LidarPoint& p : still.points) REQUIRE(std::abs(p.x - 20.0f) <= tolerance);
}

TEST_CASE("the poses of a rotating sensor are applied per firing, points stay in the LiDAR frame") {
  FlatScene s = box_room({-6, -6, -2}, {6, 6, 3});
  const sim::Raycaster rc(s);
  const double yaw_rate = 2.0;  // rad/s
  const auto pose = [yaw_rate](double t) {
    Eigen::Isometry3f T = Eigen::Isometry3f::Identity();
    T.linear() =
        Eigen::AngleAxisf(static_cast<float>(yaw_rate * t), Vector3f::UnitZ()).toRotationMatrix();
    T.translation() = Vector3f(0.5f, 0.25f, 0.0f);
    return T;
  };
  const LidarScan scan = sim::simulate_revolution(rc, pose, 0.0, all_returns_config(), 3, 0);
  REQUIRE(scan.points.size() == 69440u);
  for (std::size_t k = 0; k < scan.points.size(); k += 97) {
    const LidarPoint& p = scan.points[k];
    const double t_firing = 46.080e-6 * static_cast<double>(k / 32);
    const Vector3f p_world = pose(t_firing) * Vector3f(p.x, p.y, p.z);
    const float to_wall = std::min({6.0f - std::abs(p_world.x()), 6.0f - std::abs(p_world.y()),
                                    p_world.z() + 2.0f, 3.0f - p_world.z()});
    REQUIRE(std::abs(to_wall) <= 0.05f);  // on some face of the room
  }
}

TEST_CASE("packet tracing and single-ray tracing give the same scan, bit for bit") {
  FlatScene s = box_room({-30, -25, -2}, {35, 28, 12});
  add_wall_x(s, 8.0f, 2.0f, 1.0f, SemanticClass::kVehicle, 9);
  add_quad(s, {-3, 4, -2}, {2, 7, -2}, {2, 7, 3}, {-3, 4, 3}, SemanticClass::kObstacle, 10);
  const sim::Raycaster rc(s);
  const auto pose = [](double t) {
    Eigen::Isometry3f T = Eigen::Isometry3f::Identity();
    T.linear() =
        Eigen::AngleAxisf(static_cast<float>(0.7 * t), Vector3f::UnitZ()).toRotationMatrix();
    T.translation() = Vector3f(static_cast<float>(3.0 * t), 0.5f, 0.2f);
    return T;
  };
  const Hdl32eConfig config;
  const LidarScan packets =
      sim::simulate_revolution(rc, pose, 0.1, config, 11, 2, sim::Hdl32eTracing::kPacket16);
  const LidarScan single =
      sim::simulate_revolution(rc, pose, 0.1, config, 11, 2, sim::Hdl32eTracing::kSingleRay);
  CHECK(packets.points.size() > 60000u);
  CHECK(same_scan(packets, single));
}

TEST_CASE(
    "same seed gives the same scan for 1 and 2 threads, and another seed or revolution differs") {
  const sim::Raycaster rc(box_room({-5, -4, -1.5f}, {5, 4, 2.5f}));
  Hdl32eConfig config;
  config.dropout_probability = 0.1f;
  LidarScan one, two;
  {
    const tbb::global_control limit(tbb::global_control::max_allowed_parallelism, 1);
    one = sim::simulate_revolution(rc, static_pose(), 0.0, config, 123, 4);
  }
  {
    const tbb::global_control limit(tbb::global_control::max_allowed_parallelism, 2);
    two = sim::simulate_revolution(rc, static_pose(), 0.0, config, 123, 4);
  }
  CHECK(same_scan(one, two));
  CHECK_FALSE(same_scan(one, sim::simulate_revolution(rc, static_pose(), 0.0, config, 124, 4)));
  CHECK_FALSE(same_scan(one, sim::simulate_revolution(rc, static_pose(), 0.0, config, 123, 5)));
}

TEST_CASE("intensity: Lambertian in the incidence angle, scaled by class reflectance") {
  // The laser at 0 deg elevation, azimuth 0, meets both walls at (10, 0, 0).
  FlatScene normal_wall, tilted_wall;
  add_wall_x(normal_wall, 10.0f, 20.0f, 20.0f, SemanticClass::kBuilding, 0);
  const Eigen::AngleAxisf tilt(static_cast<float>(kPi / 3.0), Vector3f::UnitZ());  // 60 deg
  const Vector3f u = tilt * Vector3f::UnitY(), c(10, 0, 0);
  add_quad(tilted_wall, c - 5 * u - 20 * Vector3f::UnitZ(), c + 5 * u - 20 * Vector3f::UnitZ(),
           c + 5 * u + 20 * Vector3f::UnitZ(), c - 5 * u + 20 * Vector3f::UnitZ(),
           SemanticClass::kBuilding, 0);
  Hdl32eConfig config = all_returns_config();
  config.range_noise_sigma_m = 0.0f;
  auto ahead = [&](const FlatScene& s) {
    const sim::Raycaster rc(s);
    for (const LidarPoint& p :
         sim::simulate_revolution(rc, static_pose(), 0.0, config, 1, 0).points) {
      if (p.ring == 23 && p.azimuth_centideg == 0) return p;
    }
    FAIL("no point straight ahead");
    return LidarPoint{};
  };
  const LidarPoint head_on = ahead(normal_wall), grazing = ahead(tilted_wall);
  const float expected_head_on = config.intensity_gain *
                                 sim::class_info(SemanticClass::kBuilding).reflectance /
                                 (1.0f + 10.0f / config.intensity_falloff_m);
  CHECK(head_on.intensity == std::round(expected_head_on));
  CHECK(grazing.intensity < head_on.intensity);
  CHECK(grazing.intensity ==
        Approx(std::round(expected_head_on * 0.5f)).margin(1.0));  // cos 60 deg

  // A threshold above what this dark surface gives at grazing incidence drops it.
  config.min_intensity = expected_head_on * 0.75f;
  const sim::Raycaster tilted(tilted_wall);
  for (const LidarPoint& p :
       sim::simulate_revolution(tilted, static_pose(), 0.0, config, 1, 0).points) {
    REQUIRE(p.intensity >= config.min_intensity - 0.5f);
    REQUIRE(!(p.ring == 23 && p.azimuth_centideg == 0));
  }
}

TEST_CASE("invalid configurations are rejected with a reason") {
  CHECK(Hdl32eConfig{}.IsValid());
  auto rejects = [](auto mutate) {
    Hdl32eConfig c;
    mutate(c);
    std::string why;
    const bool ok = c.IsValid(&why);
    return !ok && !why.empty();
  };
  CHECK(rejects([](Hdl32eConfig& c) { c.rotation_hz = 4.9; }));
  CHECK(rejects([](Hdl32eConfig& c) { c.rotation_hz = 20.1; }));
  CHECK(rejects([](Hdl32eConfig& c) { c.rotation_hz = std::numeric_limits<double>::quiet_NaN(); }));
  CHECK(rejects([](Hdl32eConfig& c) { c.max_range_m = 0.01f; }));
  CHECK(rejects([](Hdl32eConfig& c) { c.min_range_m = 0.0f; }));
  CHECK(rejects([](Hdl32eConfig& c) { c.max_range_m = std::numeric_limits<float>::infinity(); }));
  CHECK(rejects([](Hdl32eConfig& c) { c.range_noise_sigma_m = -0.01f; }));
  CHECK(rejects([](Hdl32eConfig& c) { c.range_quantum_m = 0.0f; }));
  CHECK(rejects([](Hdl32eConfig& c) { c.dropout_probability = 1.0f; }));
  CHECK(rejects([](Hdl32eConfig& c) { c.dropout_probability = -0.1f; }));
  CHECK(rejects([](Hdl32eConfig& c) { c.intensity_gain = 0.0f; }));
  CHECK(rejects([](Hdl32eConfig& c) { c.min_intensity = 300.0f; }));
  Hdl32eConfig c;
  c.rotation_hz = 25.0;
  const sim::Raycaster rc(FlatScene{});
  CHECK_THROWS_WITH(sim::simulate_revolution(rc, static_pose(), 0.0, c, 1, 0),
                    Catch::Contains("rotation_hz"));
}

TEST_CASE(
    "on a generated site, non-watertight tracing (the default) returns what watertight tracing "
    "does") {
  // The ROBUST flag guards against rays slipping through shared edges; docs/BENCHMARKS.md turns it
  // off for speed. The evidence that on generated scenes no ray slips through: the same returns
  // with the same labels, ranges equal but for the odd one a 2 mm quantum away (the two triangle
  // tests round differently).
  sim::SceneGeneratorConfig site;
  site.size_m = 100.0f;
  site.seed = 3;
  const sim::GeneratedSite g = sim::generate_scene(site);
  REQUIRE_FALSE(g.streets.edges.empty());
  const sim::FlatScene scene = sim::flatten(g.scene);
  const sim::Raycaster fast(scene), watertight(scene, sim::RaycasterOptions{true});
  Hdl32eConfig config;
  config.range_noise_sigma_m = 0.0f;
  const Eigen::Vector2f a =
      g.streets.nodes_m[static_cast<std::size_t>(g.streets.edges.front().first)];
  const Eigen::Vector2f b =
      g.streets.nodes_m[static_cast<std::size_t>(g.streets.edges.front().second)];
  std::size_t points = 0, ranges_differ = 0;
  for (int k = 0; k < 4; ++k) {  // four places along the first street, 0.8 m above the road
    const Eigen::Vector2f p = a + (b - a) * (0.2f * static_cast<float>(k + 1));
    const auto pose = [&p](double) {
      Eigen::Isometry3f T = Eigen::Isometry3f::Identity();
      T.translation() = Vector3f(p.x(), p.y(), 0.8f);
      return T;
    };
    const auto revolution = static_cast<std::uint64_t>(k);
    const LidarScan s = sim::simulate_revolution(fast, pose, 0.0, config, 5, revolution);
    const LidarScan w = sim::simulate_revolution(watertight, pose, 0.0, config, 5, revolution);
    INFO("place " << k);
    REQUIRE(s.points.size() == w.points.size());
    for (std::size_t i = 0; i < s.points.size(); ++i) {
      const LidarPoint &x = s.points[i], &y = w.points[i];
      REQUIRE((x.ring == y.ring && x.azimuth_centideg == y.azimuth_centideg && x.label == y.label));
      REQUIRE(std::abs(x.range_m - y.range_m) <= config.range_quantum_m * 1.01f);
      ranges_differ += x.range_m != y.range_m;
    }
    points += s.points.size();
  }
  CHECK(points > 200000u);
  CHECK(ranges_differ * 1000 < points);
}

TEST_CASE(
    "with sub-rays a beam grazing a crown's edge in front of a wall returns both, the crown and "
    "the wall") {
  // A panel of tree canopy at x = 10 over y <= 0 (its edge where the beams of azimuth 0 point)
  // before a wall at x = 20: the beams of firing 0 meet both within their 2 mrad footprint.
  FlatScene s;
  add_wall_x(s, 20.0f, 30.0f, 15.0f);
  add_quad(s, {10, -10, -8}, {10, 0, -8}, {10, 0, 8}, {10, -10, 8}, SemanticClass::kTreeCanopy, 1);
  const sim::Raycaster rc(s);
  Hdl32eConfig config;
  config.range_noise_sigma_m = 0.0f;
  auto firing0 = [&](const Hdl32eConfig& c) {
    std::vector<LidarPoint> out;
    for (const LidarPoint& p : sim::simulate_revolution(rc, static_pose(), 0.0, c, 1, 0).points) {
      if (p.azimuth_centideg == 0 &&
          std::abs(p.z) < 0.5f * p.range_m * std::sin(10.0 * kPi / 180.0))
        out.push_back(p);
    }
    return out;
  };
  // One ray per beam: exactly on the edge it meets one surface or the other, never both.
  for (const sim::Hdl32eReturnMode mode :
       {sim::Hdl32eReturnMode::kStrongest, sim::Hdl32eReturnMode::kDual}) {
    config.return_mode = mode;
    const std::vector<LidarPoint> single = firing0(config);
    std::set<std::uint16_t> rings;
    for (const LidarPoint& p : single) CHECK(rings.insert(p.ring).second);
  }
  config.sub_rays = 16;
  config.return_mode = sim::Hdl32eReturnMode::kDual;
  const std::vector<LidarPoint> dual = firing0(config);
  std::size_t both = 0;
  for (std::uint16_t ring = 0; ring < 32; ++ring) {
    const LidarPoint* crown = nullptr;
    const LidarPoint* wall = nullptr;
    for (const LidarPoint& p : dual) {
      if (p.ring != ring) continue;
      if ((p.label & 0xFFFFu) == static_cast<std::uint32_t>(SemanticClass::kTreeCanopy)) crown = &p;
      if ((p.label & 0xFFFFu) == static_cast<std::uint32_t>(SemanticClass::kBuilding)) wall = &p;
    }
    if (crown == nullptr || wall == nullptr) continue;
    ++both;
    const float cos_el = std::cos(static_cast<float>(
        sim::hdl32e_elevations_deg()[static_cast<std::size_t>(sim::hdl32e_laser(ring))] * kPi /
        180.0));
    CHECK(crown->range_m * cos_el == Approx(10.0f).margin(0.01f));
    CHECK(wall->range_m * cos_el == Approx(20.0f).margin(0.01f));
    // The farther one is the last return; the crown (more reflective, nearer, about half the
    // footprint) the strongest; each with its share of the energy.
    CHECK(wall->returns == LidarPoint::kReturnLast);
    CHECK(crown->returns == LidarPoint::kReturnStrongest);
    CHECK(crown->intensity < 400.0f * 0.5f / 1.1f);
  }
  CHECK(both >= 7);  // the rings of |elevation| <= 4 deg (those kept above)
  // Last mode reports the wall for those beams; strongest mode the crown.
  config.return_mode = sim::Hdl32eReturnMode::kLast;
  std::size_t last_wall = 0;
  for (const LidarPoint& p : firing0(config))
    last_wall +=
        (p.label & 0xFFFFu) == static_cast<std::uint32_t>(SemanticClass::kBuilding) ? 1 : 0;
  CHECK(last_wall >= 7);
  // The reference tracing agrees bit for bit with the packets.
  const LidarScan fast =
      sim::simulate_revolution(rc, static_pose(), 0.0, config, 1, 0, sim::Hdl32eTracing::kPacket16);
  const LidarScan slow = sim::simulate_revolution(rc, static_pose(), 0.0, config, 1, 0,
                                                  sim::Hdl32eTracing::kSingleRay);
  REQUIRE(fast.points.size() == slow.points.size());
  for (std::size_t i = 0; i < fast.points.size(); ++i)
    REQUIRE(std::memcmp(&fast.points[i], &slow.points[i], sizeof(LidarPoint)) == 0);
}

TEST_CASE(
    "one sub-ray in strongest mode is the single-ray model bit for bit, and the beam model is "
    "deterministic") {
  const FlatScene s = box_room({-7, -4, -1.5f}, {12, 9, 3.5f});
  const sim::Raycaster rc(s);
  Hdl32eConfig config;
  config.dropout_probability = 0.1f;
  const LidarScan a = sim::simulate_revolution(rc, static_pose(), 2.0, config, 5, 3);
  config.return_mode =
      sim::Hdl32eReturnMode::kDual;  // one ray: one return, in the beam model's code
  const LidarScan b = sim::simulate_revolution(rc, static_pose(), 2.0, config, 5, 3);
  REQUIRE(a.points.size() == b.points.size());
  for (std::size_t i = 0; i < a.points.size(); ++i)
    REQUIRE(std::memcmp(&a.points[i], &b.points[i], sizeof(LidarPoint)) == 0);
  config.sub_rays = 8;
  const LidarScan c1 = sim::simulate_revolution(rc, static_pose(), 2.0, config, 5, 3);
  const LidarScan c2 = sim::simulate_revolution(rc, static_pose(), 2.0, config, 5, 3);
  REQUIRE(c1.points.size() == c2.points.size());
  for (std::size_t i = 0; i < c1.points.size(); ++i)
    REQUIRE(std::memcmp(&c1.points[i], &c2.points[i], sizeof(LidarPoint)) == 0);
  config.sub_rays = 65;
  CHECK_THROWS_AS(sim::simulate_revolution(rc, static_pose(), 2.0, config, 5, 3),
                  std::runtime_error);
}

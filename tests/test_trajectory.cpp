#include <catch2/catch.hpp>
#include <cmath>
#include <cstdint>
#include <vector>

#include "sim/trajectory.hpp"

using Eigen::Vector2d;

namespace {
double wrap(double a) { return std::atan2(std::sin(a), std::cos(a)); }
}  // namespace

TEST_CASE("a straight route is driven at constant speed") {
  const sim::Route route({{0, 0}, {10, 0}}, 2.0);
  CHECK(route.length_m() == Approx(10.0));
  CHECK(route.duration_s() == Approx(5.0));
  const sim::Pose2 p = route.at_time(2.5);
  CHECK(p.position_m.x() == Approx(5.0));
  CHECK(p.position_m.y() == Approx(0.0).margin(1e-12));
  CHECK(p.yaw_rad == Approx(0.0).margin(1e-12));
  CHECK(route.at_time(100.0).position_m.x() == Approx(10.0));  // clamped at the end
}

TEST_CASE("corners are rounded by arcs of the requested radius") {
  const double r = 3.0;
  const sim::Route route({{0, 0}, {20, 0}, {20, 20}}, 1.0, r);
  // Two legs of 20 m each lose r on both sides of the corner; the quarter arc adds pi r / 2.
  CHECK(route.length_m() == Approx(40.0 - 2 * r + M_PI * r / 2));
  // The arc's midpoint lies at distance r from the arc centre (17, 3).
  const sim::Pose2 mid = route.at_distance(20.0 - r + M_PI * r / 4);
  CHECK((mid.position_m - Vector2d(17, 3)).norm() == Approx(r));
  CHECK(mid.yaw_rad == Approx(M_PI / 4));
  const sim::Pose2 end = route.at_distance(route.length_m());
  CHECK((end.position_m - Vector2d(20, 20)).norm() == Approx(0.0).margin(1e-9));
  CHECK(end.yaw_rad == Approx(M_PI / 2));
  // Heading is continuous: no jump between samples 1 cm apart.
  double max_jump = 0.0;
  sim::Pose2 prev = route.at_distance(0.0);
  for (double s = 0.01; s <= route.length_m(); s += 0.01) {
    const sim::Pose2 p = route.at_distance(s);
    max_jump = std::max(max_jump, std::abs(wrap(p.yaw_rad - prev.yaw_rad)));
    CHECK((p.position_m - prev.position_m).norm() <= 0.0100001);
    prev = p;
  }
  CHECK(max_jump < 0.01 / r + 1e-9);
}

TEST_CASE("bad routes are rejected") {
  CHECK_THROWS_AS(sim::Route({{0, 0}}, 1.0), std::invalid_argument);
  CHECK_THROWS_AS(sim::Route({{0, 0}, {0, 0}}, 1.0), std::invalid_argument);
  CHECK_THROWS_AS(sim::Route({{0, 0}, {NAN, 1}}, 1.0), std::invalid_argument);
  CHECK_THROWS_AS(sim::Route({{0, 0}, {1, 1}}, 0.0), std::invalid_argument);
}

TEST_CASE("SLAM without drift is the true trajectory in the first pose's frame") {
  const sim::Route route({{10, 5}, {40, 5}, {40, 30}, {0, 30}}, 1.5);
  std::vector<double> times;
  for (double t = 0; t < route.duration_s(); t += 1.0) times.push_back(t);
  sim::SlamDriftConfig none;
  none.scale_error = 0.0;
  none.heading_walk_rad_per_sqrt_m = 0.0;
  none.position_noise_m_per_sqrt_m = 0.0;
  const std::vector<sim::Pose2> slam = sim::simulate_slam(route, times, none, 7);
  REQUIRE(slam.size() == times.size());
  const sim::Pose2 first = route.at_time(0.0);
  const Eigen::Rotation2Dd R0(first.yaw_rad);
  for (std::size_t k = 0; k < times.size(); ++k) {
    const sim::Pose2 truth = route.at_time(times[k]);
    const Vector2d expected = R0.inverse() * (truth.position_m - first.position_m);
    CHECK((slam[k].position_m - expected).norm() < 1e-9);
    CHECK(wrap(slam[k].yaw_rad - (truth.yaw_rad - first.yaw_rad)) == Approx(0.0).margin(1e-9));
  }
}

TEST_CASE("SLAM scale error scales a straight drive, and drift is seeded") {
  const sim::Route route({{0, 0}, {100, 0}}, 2.0);
  const std::vector<double> times{0.0, 10.0, 20.0, 50.0};
  sim::SlamDriftConfig scale_only;
  scale_only.scale_error = 0.05;
  scale_only.heading_walk_rad_per_sqrt_m = 0.0;
  scale_only.position_noise_m_per_sqrt_m = 0.0;
  const auto slam = sim::simulate_slam(route, times, scale_only, 1);
  CHECK(slam.back().position_m.x() == Approx(105.0));
  CHECK(slam.back().position_m.y() == Approx(0.0).margin(1e-9));

  const sim::SlamDriftConfig drift;  // defaults
  const auto a = sim::simulate_slam(route, times, drift, 3);
  const auto b = sim::simulate_slam(route, times, drift, 3);
  const auto c = sim::simulate_slam(route, times, drift, 4);
  CHECK(a.back().position_m == b.back().position_m);
  CHECK(a.back().position_m != c.back().position_m);

  // The drift's magnitude, over 200 seeds of the same 100 m drive sampled every 2 m. Each 2 m
  // increment adds heading_walk * sqrt(2 m) * N(0, 1) to the heading and accumulates it, so the
  // heading error after d metres is N(0, heading_walk^2 d): a random walk, whatever the step.
  // The white position noise is added to each increment the same way, so with no heading walk
  // the position error per axis is N(0, position_noise^2 d), around the scaled distance.
  // 200 samples estimate a standard deviation to ~5 %: 20 % tolerance fails a sqrt(10) error.
  std::vector<double> every_second;
  for (double t = 0.0; t <= 50.0; t += 1.0) every_second.push_back(t);  // d = 2 t metres
  constexpr int kSeeds = 200;
  struct Moments {
    double sum = 0.0, sum2 = 0.0;
    void add(double v) {
      sum += v;
      sum2 += v * v;
    }
    double mean() const { return sum / kSeeds; }
    double stddev() const { return std::sqrt(sum2 / kSeeds - mean() * mean()); }
  };
  const std::size_t k24 = 12, k50 = 25, k100 = 50;  // every_second[k] * 2 m/s = 24 m, 50 m, 100 m
  REQUIRE(every_second.size() == 51u);
  Moments yaw24, yaw50, yaw100, yaw_last_half;
  for (int seed = 0; seed < kSeeds; ++seed) {
    const auto run =
        sim::simulate_slam(route, every_second, drift, static_cast<std::uint64_t>(seed));
    REQUIRE(run.size() == every_second.size());
    yaw24.add(run[k24].yaw_rad);
    yaw50.add(run[k50].yaw_rad);
    yaw100.add(run[k100].yaw_rad);
    yaw_last_half.add(wrap(run[k100].yaw_rad - run[k50].yaw_rad));  // independent increments
  }
  const double h = drift.heading_walk_rad_per_sqrt_m;
  REQUIRE(h == 0.002);  // the documented default
  CHECK(yaw24.stddev() == Approx(h * std::sqrt(24.0)).epsilon(0.2));
  CHECK(yaw50.stddev() == Approx(h * std::sqrt(50.0)).epsilon(0.2));
  CHECK(yaw100.stddev() == Approx(h * std::sqrt(100.0)).epsilon(0.2));
  CHECK(yaw_last_half.stddev() == Approx(h * std::sqrt(50.0)).epsilon(0.2));
  CHECK(std::abs(yaw100.mean()) < 0.3 * h * std::sqrt(100.0));  // unbiased

  sim::SlamDriftConfig noise_only = drift;  // defaults but no heading walk
  noise_only.heading_walk_rad_per_sqrt_m = 0.0;
  Moments x50, y50, x100, y100, yaw_noise_only;
  for (int seed = 0; seed < kSeeds; ++seed) {
    const auto run =
        sim::simulate_slam(route, every_second, noise_only, static_cast<std::uint64_t>(seed));
    x50.add(run[k50].position_m.x());
    y50.add(run[k50].position_m.y());
    x100.add(run[k100].position_m.x());
    y100.add(run[k100].position_m.y());
    yaw_noise_only.add(std::abs(run[k100].yaw_rad));
  }
  const double p = drift.position_noise_m_per_sqrt_m, s = drift.scale_error;
  REQUIRE(p == 0.01);
  REQUIRE(s == 0.01);
  CHECK(yaw_noise_only.sum == 0.0);  // position noise never turns the heading
  CHECK(x50.mean() == Approx((1.0 + s) * 50.0).margin(0.3 * p * std::sqrt(50.0)));
  CHECK(x100.mean() == Approx((1.0 + s) * 100.0).margin(0.3 * p * std::sqrt(100.0)));
  CHECK(std::abs(y100.mean()) < 0.3 * p * std::sqrt(100.0));
  CHECK(x50.stddev() == Approx(p * std::sqrt(50.0)).epsilon(0.2));
  CHECK(y50.stddev() == Approx(p * std::sqrt(50.0)).epsilon(0.2));
  CHECK(x100.stddev() == Approx(p * std::sqrt(100.0)).epsilon(0.2));
  CHECK(y100.stddev() == Approx(p * std::sqrt(100.0)).epsilon(0.2));
}

TEST_CASE("GPS error has the configured spread and is time-correlated") {
  const sim::Route route({{0, 0}, {10000, 0}}, 1.0);
  std::vector<double> times;
  for (double t = 0; t < 10000; t += 1.0) times.push_back(t);
  sim::GpsConfig cfg;
  cfg.sigma_m = 2.0;
  cfg.correlation_time_s = 30.0;
  const auto fixes = sim::simulate_gps(route, times, cfg, 11);
  double sum2 = 0.0, step2 = 0.0;
  for (std::size_t k = 0; k < times.size(); ++k) {
    const Vector2d e = fixes[k] - route.at_time(times[k]).position_m;
    sum2 += e.squaredNorm() / 2.0;
    if (k > 0)
      step2 += (e - (fixes[k - 1] - route.at_time(times[k - 1]).position_m)).squaredNorm() / 2.0;
  }
  const double sigma = std::sqrt(sum2 / static_cast<double>(times.size()));
  CHECK(sigma == Approx(2.0).epsilon(0.15));
  // A 1 s step of a 30 s Gauss-Markov process changes the error by sigma*sqrt(2(1-a)) ~ 0.36 m.
  const double step = std::sqrt(step2 / static_cast<double>(times.size() - 1));
  CHECK(step == Approx(2.0 * std::sqrt(2.0 * (1.0 - std::exp(-1.0 / 30.0)))).epsilon(0.1));
}

TEST_CASE("random street routes follow edges for the requested length") {
  // A 3 x 3 grid of intersections 50 m apart.
  std::vector<Eigen::Vector2f> nodes;
  std::vector<std::pair<int, int>> edges;
  for (int j = 0; j < 3; ++j)
    for (int i = 0; i < 3; ++i)
      nodes.emplace_back(50.0f * static_cast<float>(i), 50.0f * static_cast<float>(j));
  for (int j = 0; j < 3; ++j)
    for (int i = 0; i < 3; ++i) {
      if (i < 2) edges.emplace_back(j * 3 + i, j * 3 + i + 1);
      if (j < 2) edges.emplace_back(j * 3 + i, (j + 1) * 3 + i);
    }
  const auto route = sim::random_street_route(nodes, edges, 275.0, 5);
  double length = 0.0;
  for (std::size_t k = 1; k < route.size(); ++k) {
    const Vector2d d = route[k] - route[k - 1];
    length += d.norm();
    CHECK((std::abs(d.x()) < 1e-9 || std::abs(d.y()) < 1e-9));  // along a grid street
  }
  CHECK(length == Approx(275.0));
  CHECK(route == sim::random_street_route(nodes, edges, 275.0, 5));
}

TEST_CASE(
    "routes beyond the limits are refused: 50 km, 100000 waypoints, streets shorter than 1 cm") {
  CHECK_THROWS_WITH(sim::Route({{0, 0}, {30000, 0}, {30000, 30000}}, 1.0),
                    Catch::Contains("at most 50000 m"));
  CHECK_NOTHROW(sim::Route({{0, 0}, {25000, 0}, {25000, 25000}}, 1.0));
  std::vector<Vector2d> many;
  for (std::size_t i = 0; i <= sim::kMaxRouteWaypoints; ++i)
    many.emplace_back(static_cast<double>(i % 2), static_cast<double>(i));
  CHECK_THROWS_WITH(sim::Route(many, 1.0), Catch::Contains("at most 100000 waypoints"));
  CHECK_THROWS_AS(sim::Route({{0, 0}, {1, 1}}, 1.0, INFINITY), std::invalid_argument);

  const std::vector<Eigen::Vector2f> nodes{{0, 0}, {50, 0}, {50, 0.001f}};
  const std::vector<std::pair<int, int>> edges{{0, 1}};
  for (const double length : {1e9, 4294967296.0, 0.0, -1.0, static_cast<double>(NAN), 50000.01}) {
    INFO(length);
    CHECK_THROWS_WITH(sim::random_street_route(nodes, edges, length, 1),
                      Catch::Contains("length must be in (0, 50000]"));
  }
  CHECK(sim::random_street_route(nodes, edges, 50000.0, 1).size() == 1001);  // 1000 edges of 50 m
  // A street of 1 mm would make the walk take 5e7 steps for 50 km; one of 0 m would never end.
  CHECK_THROWS_WITH(sim::random_street_route(nodes, {{0, 1}, {1, 2}}, 100.0, 1),
                    Catch::Contains("shorter than 1 cm"));
}

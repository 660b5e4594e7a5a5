// Particle filter (§III-C) on a synthetic likelihood.
#include <catch2/catch.hpp>
#include <cmath>
#include <map>
#include <utility>

#include "localizer/particle_filter.hpp"

using namespace localizer;

namespace {

std::vector<cv::Point> grid_pixels(int size) {
  std::vector<cv::Point> px;
  for (int r = 0; r < size; ++r)
    for (int c = 0; c < size; ++c) px.emplace_back(c, r);
  return px;
}

// A Gaussian bump S(y) = exp(-|y - c|^2 / (2 s^2)) inside the 300 x 300 grid, 0 outside.
std::function<double(const Eigen::Vector2d&)> bump(Eigen::Vector2d c, double s) {
  return [c, s](const Eigen::Vector2d& y) {
    if (y.x() < 0 || y.y() < 0 || y.x() >= 300 || y.y() >= 300) return 0.0;
    return std::exp(-(y - c).squaredNorm() / (2.0 * s * s));
  };
}

}  // namespace

TEST_CASE("particle filter converges on a Gaussian bump and follows it", "[particle_filter]") {
  ParticleFilter pf(ParticleFilterConfig{}, 7);
  pf.init_uniform(grid_pixels(300));
  Eigen::Vector2d truth(210.0, 80.0);
  const Eigen::Vector2d velocity(-6.0, 4.0);
  for (int t = 0; t < 15; ++t) {
    if (t > 0) {
      truth += velocity;
      pf.predict(velocity);
    }
    pf.update(bump(truth, 12.0), std::nullopt);
  }
  CHECK((pf.estimate() - truth).norm() < 3.0);
  CHECK(pf.spread_px() < 15.0);
  // With a prior centred on the truth, too.
  pf.predict(velocity);
  truth += velocity;
  pf.update(bump(truth, 12.0), Gaussian2{truth, 25.0 * Eigen::Matrix2d::Identity()});
  CHECK((pf.estimate() - truth).norm() < 3.0);
  CHECK(pf.effective_sample_size() > 100.0);
}

TEST_CASE("particle filter is deterministic for a seed", "[particle_filter]") {
  auto run = [](std::uint64_t seed) {
    ParticleFilter pf(ParticleFilterConfig{}, seed);
    pf.init_uniform(grid_pixels(300));
    for (int t = 0; t < 4; ++t) {
      pf.predict({1.0, 2.0});
      pf.update(bump({150.0, 150.0}, 20.0), std::nullopt);
    }
    return pf;
  };
  const ParticleFilter a = run(3), b = run(3), c = run(4);
  CHECK(a.particles() == b.particles());
  CHECK(a.weights() == b.weights());
  CHECK(a.estimate() == b.estimate());
  CHECK(a.particles() != c.particles());
}

TEST_CASE(
    "predict: mean displacement is the prior displacement, noise fills a disc of radius lambda",
    "[particle_filter]") {
  ParticleFilterConfig config;
  config.num_particles = 20000;
  ParticleFilter pf(config, 11);
  pf.init_uniform({cv::Point(100, 100)});
  const std::vector<Eigen::Vector2d> before = pf.particles();
  const Eigen::Vector2d delta(3.0, -5.0);
  pf.predict(delta);
  Eigen::Vector2d mean = Eigen::Vector2d::Zero();
  double mean_sq = 0.0, max_r = 0.0;
  for (std::size_t i = 0; i < before.size(); ++i) {
    const Eigen::Vector2d u = pf.particles()[i] - before[i] - delta;
    mean += u;
    mean_sq += u.squaredNorm();
    max_r = std::max(max_r, u.norm());
  }
  mean /= static_cast<double>(before.size());
  mean_sq /= static_cast<double>(before.size());
  // Uniform disc: E[u] = 0 (no +lambda/2 bias), E|u|^2 = lambda^2 / 2.
  CHECK(mean.norm() < 0.3);  // standard error ~ 15 / sqrt(2 * 20000 / 2) ~ 0.075 per axis
  CHECK(mean_sq == Approx(15.0 * 15.0 / 2.0).epsilon(0.03));
  CHECK(max_r <= 15.0);
  CHECK(max_r > 14.9);
}

TEST_CASE("all-zero likelihood: prior-only weights, or uniform reinitialisation",
          "[particle_filter]") {
  const auto zero = [](const Eigen::Vector2d&) { return 0.0; };
  ParticleFilter pf(ParticleFilterConfig{}, 5);
  pf.init_uniform(grid_pixels(300));
  const Eigen::Vector2d mean(40.0, 250.0);
  pf.update(zero, Gaussian2{mean, 100.0 * Eigen::Matrix2d::Identity()});
  CHECK((pf.estimate() - mean).norm() < 5.0);  // weights = the prior alone
  pf.predict({0.0, 0.0});                      // resamples around the prior
  pf.update(zero, std::nullopt);               // no information at all: global localisation again
  CHECK((pf.estimate() - Eigen::Vector2d(150.0, 150.0)).norm() < 10.0);
  CHECK(pf.spread_px() > 100.0);
}

TEST_CASE("particle filter rejects bad input", "[particle_filter]") {
  ParticleFilterConfig bad;
  bad.num_particles = 0;
  CHECK_THROWS_AS(ParticleFilter(bad, 1), std::runtime_error);
  ParticleFilter pf(ParticleFilterConfig{}, 1);
  CHECK_THROWS_AS(pf.init_uniform({}), std::runtime_error);
  pf.init_uniform(grid_pixels(10));
  CHECK_THROWS_AS(pf.update([](const Eigen::Vector2d&) { return -1.0; }, std::nullopt),
                  std::runtime_error);
  CHECK_THROWS_AS(pf.update([](const Eigen::Vector2d&) { return NAN; }, std::nullopt),
                  std::runtime_error);
  CHECK_THROWS_AS(pf.update([](const Eigen::Vector2d&) { return 1.0; },
                            Gaussian2{{0, 0}, Eigen::Matrix2d::Zero()}),
                  std::runtime_error);
  CHECK_THROWS_AS(pf.predict({NAN, 0.0}), std::runtime_error);
}

TEST_CASE("systematic resampling: particle i gets floor or ceil of n w_i copies, and nothing else",
          "[particle_filter]") {
  // 1000 particles, each at its own position; a likelihood that gives them very different
  // weights. With no motion noise, predict() only resamples, so the new cloud is made of copies.
  ParticleFilterConfig config;
  config.num_particles = 1000;
  config.lambda_px = 0.0;
  ParticleFilter pf(config, 11);
  pf.init_uniform(grid_pixels(300));
  const std::vector<Eigen::Vector2d> before = pf.particles();
  pf.update(bump({120.0, 170.0}, 60.0), std::nullopt);
  const std::vector<double> w = pf.weights();
  double sum = 0.0;
  for (double x : w) sum += x;
  REQUIRE(sum == Approx(1.0).epsilon(1e-12));
  const Eigen::Vector2d mean_before = pf.estimate();
  pf.predict({0.0, 0.0});

  std::map<std::pair<double, double>, int> copies;
  for (const Eigen::Vector2d& p : pf.particles()) ++copies[{p.x(), p.y()}];
  std::size_t survivors = 0;
  double max_weight = 0.0;
  for (std::size_t i = 0; i < before.size(); ++i) {
    const auto it = copies.find({before[i].x(), before[i].y()});
    const int c = it == copies.end() ? 0 : it->second;
    const double expected = 1000.0 * w[i];
    INFO("particle " << i << ": weight " << w[i] << ", " << c << " copies");
    CHECK(c >= static_cast<int>(std::floor(expected)));
    CHECK(c <= static_cast<int>(std::ceil(expected)));
    survivors += c > 0 ? 1 : 0;
    max_weight = std::max(max_weight, w[i]);
  }
  int total = 0;
  for (const auto& [p, c] : copies) total += c;
  CHECK(total == 1000);
  CHECK(copies.size() == survivors);  // every particle is a copy of one before
  REQUIRE(max_weight >
          2.0 / 1000.0);  // the test means something: some particles get several copies
  // Equal weights afterwards, and the mean is kept to within the resampling error.
  for (double x : pf.weights()) CHECK(x == 1.0 / 1000.0);
  CHECK((pf.estimate() - mean_before).norm() < 2.0);
}
